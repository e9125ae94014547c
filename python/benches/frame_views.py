"""A frame lit once against a render per view: `python python/benches/frame_views.py [WxH…]`
(the module installed, e.g. by python/run-tests into target/python-venv). Renders the bundled
example from three cameras both ways, alternating, and prints the medians and their ratio."""

import statistics
import sys
import time
from pathlib import Path

import pyrolight

SCENE = Path(__file__).resolve().parents[2] / "scenes" / "example.toml"


def seconds(f):
    t = time.perf_counter()
    f()
    return time.perf_counter() - t


def main(sizes):
    for size in sizes:
        res = [int(x) for x in size.lower().split("x")]
        over = {"camera.resolution": res}
        t = time.perf_counter()
        lit = pyrolight.Frame(SCENE, overrides=over)
        lighting = time.perf_counter() - t
        fresh, views = [], []
        for i in range(3):
            camera = {"position": [2.0 + i, -3.5, 1.5]}
            view = {**over, **{f"camera.{k}": v for k, v in camera.items()}}
            fresh.append(seconds(lambda: pyrolight.render(SCENE, overrides=view)))
            views.append(seconds(lambda: lit.render(camera=camera)))
        a, b = statistics.median(fresh), statistics.median(views)
        print(f"{res[0]}×{res[1]}: lighting once {lighting:.2f} s; render per view {a:.2f} s; "
              f"Frame.render per view {b:.2f} s: {a / b:.1f}× faster")


if __name__ == "__main__":
    main(sys.argv[1:] or ["320x240", "960x540"])
