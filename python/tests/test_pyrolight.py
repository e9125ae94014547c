"""The Python module against the CLI: images bit for bit, AOV shapes and dtypes, exceptions by
exit code, scenes from text and dicts, threads, progress and cancellation.

The CLI is ``$PYROLIGHT_CLI`` (``python/run-tests`` sets it to the build ``cargo test`` made);
the tests render the bundled example at 64×48, single-scattered but where they say (a second or
two each: the lighting does not shrink with the image)."""

import _thread
import os
import pathlib
import shutil
import subprocess
import threading
import time
import tomllib

import numpy as np
import pytest

import pyrolight

REPO = pathlib.Path(__file__).resolve().parents[2]
EXAMPLE = REPO / "scenes" / "example.toml"
CACHE = REPO / "scenes" / "explosion.0016.vdb"
# Single scattering keeps each render to a second or two; the bit-for-bit test renders the
# default multiple scattering too.
SMALL = {"camera.resolution": [64, 48], "render.spp": 4, "lighting.bounces": 0}
CLI = os.environ.get("PYROLIGHT_CLI", str(REPO / "target" / "release" / "pyrolight"))


def cli(*args):
    if not os.path.exists(CLI):
        pytest.skip(f"no CLI at {CLI} (set PYROLIGHT_CLI)")
    return subprocess.run([CLI, *map(str, args)], capture_output=True, text=True)


def set_args(overrides):
    out = []
    for k, v in overrides.items():
        out += ["--set", f"{k}={pyrolight._toml_value(v)}"]
    return out


def test_render_equals_the_cli_bit_for_bit(tmp_path):
    over = {**SMALL, "lighting.bounces": 2, "output.half": False}
    image = pyrolight.render(EXAMPLE, overrides=over)
    exr = tmp_path / "cli.exr"
    r = cli("render", EXAMPLE, "-q", "-o", exr, *set_args(over))
    assert r.returncode == 0, r.stderr
    assert np.array_equal(pyrolight.read_exr(exr), image.rgb)
    # What the module writes is what the CLI writes.
    image.write(tmp_path / "py.exr")
    assert np.array_equal(pyrolight.read_exr(tmp_path / "py.exr"), pyrolight.read_exr(exr))
    assert (tmp_path / "py.png").read_bytes() == (tmp_path / "cli.png").read_bytes()


def test_aovs_have_the_image_shape_and_float32():
    image = pyrolight.render(EXAMPLE, overrides=SMALL)
    channels = {"beauty": 4, "emission": 3, "scattering": 3, "multiple_scattering": 3, "depth": 1}
    assert set(image.aovs) == set(channels)
    for name, c in channels.items():
        a = image.aovs[name]
        assert a.shape == (48, 64, c) and a.dtype == np.float32, (name, a.shape, a.dtype)
    assert image.beauty is image.aovs["beauty"]
    # The beauty's RGB is the sum of its light (over a black background).
    total = image.emission + image.scattering + image.multiple_scattering
    assert np.allclose(image.rgb, total, rtol=1e-4, atol=1e-6)
    assert image.rgb.max() > 0
    assert image.stats["width"] == 64 and image.stats["lights"] > 0
    assert set(image.stats["timings"]) >= {"load", "illumination", "render"}


def test_a_scene_as_text_or_dict_renders_as_its_file(tmp_path):
    text = EXAMPLE.read_text().replace('path = "explosion.0016.vdb"', f'path = "{CACHE}"')
    from_file = pyrolight.render(EXAMPLE, overrides=SMALL)
    from_text = pyrolight.render(text, overrides=SMALL)
    from_dict = pyrolight.render(tomllib.loads(text), overrides=SMALL)
    assert np.array_equal(from_text.beauty, from_file.beauty)
    assert np.array_equal(from_dict.beauty, from_file.beauty)


def test_a_frame_of_a_sequence(tmp_path):
    shutil.copy(CACHE, tmp_path / "explosion.0016.vdb")
    scene = tomllib.loads(EXAMPLE.read_text())
    scene["volume"]["path"] = str(tmp_path / "explosion.{frame:04}.vdb")
    image = pyrolight.render(scene, frame=16, overrides=SMALL)
    assert image.stats["frame"] == 16
    assert np.array_equal(image.beauty, pyrolight.render(EXAMPLE, overrides=SMALL).beauty)
    with pytest.raises(pyrolight.UsageError, match="frame pattern"):
        pyrolight.render(scene, overrides=SMALL)
    with pytest.raises(pyrolight.InputError) as e:
        pyrolight.render(scene, frame=17, overrides=SMALL)
    assert e.value.code == 3 and "explosion.0017.vdb" in str(e.value)


@pytest.mark.parametrize(
    "call, error, code, says",
    [
        (lambda: pyrolight.render(EXAMPLE.with_name("missing.toml")), pyrolight.SceneError, 4, "missing.toml"),
        (lambda: pyrolight.render(EXAMPLE, overrides={"volume.density_scale": -1}), pyrolight.SceneError, 4, "density_scale"),
        (lambda: pyrolight.render(EXAMPLE, overrides=["volume.nonsense=1"]), pyrolight.SceneError, 4, "nonsense"),
        (lambda: pyrolight.render({"volume": {"path": "/nonexistent/x.vdb"}}), pyrolight.InputError, 3, "x.vdb"),
        (lambda: pyrolight.render(EXAMPLE, method="raytrace"), pyrolight.UsageError, 2, "raytrace"),
        (lambda: pyrolight.render(EXAMPLE, overrides={**SMALL, "render.memory_limit": 0.001}), pyrolight.RefusedError, 6, "memory"),
        (lambda: pyrolight.info(EXAMPLE), pyrolight.InputError, 3, "example.toml"),
        (lambda: pyrolight.read_exr(EXAMPLE), pyrolight.InputError, 3, "example.toml"),
    ],
)
def test_errors_are_the_cli_exit_codes(call, error, code, says):
    with pytest.raises(error) as e:
        call()
    assert isinstance(e.value, pyrolight.PyrolightError)
    assert e.value.code == code and says in str(e.value), str(e.value)


def test_an_output_over_an_input_is_refused_and_nothing_is_written(tmp_path):
    image = pyrolight.render(EXAMPLE, overrides=SMALL)
    with pytest.raises(pyrolight.OutputError) as e:
        image.write(CACHE.with_suffix(".exr"), png=CACHE)
    assert e.value.code == 5
    assert not CACHE.with_suffix(".exr").exists()
    with pytest.raises(pyrolight.OutputError):
        image.write(tmp_path / "no_such_dir" / "o.exr")
    assert list(tmp_path.iterdir()) == []


def test_threads_and_two_python_threads_give_the_same_image():
    one = pyrolight.render(EXAMPLE, overrides=SMALL, threads=1)
    results = [None, None]

    def work(i):
        results[i] = pyrolight.render(EXAMPLE, overrides=SMALL, threads=2)

    workers = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    for r in results:
        assert np.array_equal(r.beauty, one.beauty)


def test_progress_reports_fractions_by_stage_and_its_exception_stops_the_render():
    seen = []
    pyrolight.render(EXAMPLE, overrides=SMALL, progress=lambda f, stage: seen.append((f, stage)))
    stages = {s for _, s in seen}
    assert {"illumination", "render"} <= stages, stages
    assert all(0.0 <= f <= 1.0 for f, _ in seen)
    assert (1.0, "render") in seen

    class Stop(Exception):
        pass

    def stop(f, stage):
        raise Stop(stage)

    with pytest.raises(Stop):
        pyrolight.render(EXAMPLE, overrides=SMALL, progress=stop)


def interrupt_after(seconds):
    timer = threading.Timer(seconds, _thread.interrupt_main)
    timer.start()
    return timer


def test_ctrl_c_cancels_a_render_within_a_second():
    # The full-size example takes seconds; the interrupt comes while its lighting is built.
    start = time.monotonic()
    timer = interrupt_after(0.5)
    with pytest.raises(KeyboardInterrupt):
        pyrolight.render(EXAMPLE, overrides={"camera.resolution": [480, 270]})
    timer.join()
    assert time.monotonic() - start < 1.5
    # The module renders normally after a cancelled render.
    assert pyrolight.render(EXAMPLE, overrides=SMALL).rgb.max() > 0


def test_a_cancelled_bake_leaves_no_file(tmp_path):
    out = tmp_path / "baked.vdb"
    timer = interrupt_after(0.5)
    with pytest.raises(KeyboardInterrupt):
        pyrolight.bake(EXAMPLE, out, overrides={"lighting.bounces": 8})
    timer.join()
    assert list(tmp_path.iterdir()) == []


def test_bake_info_and_compare(tmp_path):
    out = tmp_path / "baked.vdb"
    pyrolight.bake(EXAMPLE, out, overrides=SMALL)
    grids = {g["name"]: g for g in pyrolight.info(out)}
    assert grids["scatter"]["value_type"] == "vec3s" and grids["density"]["active_voxels"] > 0
    image = pyrolight.render(EXAMPLE, overrides=SMALL)
    image.write(tmp_path / "a.exr", png=False)
    assert not (tmp_path / "a.png").exists()
    same = pyrolight.compare(tmp_path / "a.exr", tmp_path / "a.exr")
    assert same["rel_rmse_lum"] == 0.0 and same["mean_lum_ratio"] == 1.0
    pyrolight.render(EXAMPLE, overrides={**SMALL, "volume.emission.intensity": 2.0}).write(tmp_path / "b.exr")
    brighter = pyrolight.compare(tmp_path / "a.exr", tmp_path / "b.exr")
    assert 1.9 < brighter["mean_lum_ratio"] < 2.1


def test_the_extension_exports_only_its_initialiser_and_the_bridge_glue():
    # A host (Blender, Houdini, Maya) loads its own OpenVDB, TBB and Boost: the shim's C++ (with
    # the OpenVDB templates instantiated in it) must stay local to the extension.
    nm = shutil.which("nm")
    if nm is None:
        pytest.skip("no nm (binutils)")
    so = pathlib.Path(pyrolight._native.__file__)
    out = subprocess.run([nm, "-D", "--defined-only", so], capture_output=True, text=True, check=True).stdout
    names = [line.split()[-1] for line in out.splitlines() if line.strip()]
    assert "PyInit__native" in names
    strays = [n for n in names if n != "PyInit__native" and not n.startswith("cxxbridge1$")]
    assert strays == [], strays[:10]


def test_light_rig_writes_the_usd_layer_and_its_json(tmp_path):
    usd, js = pyrolight.light_rig(EXAMPLE, tmp_path / "rig.usda", max_lights=16)
    text = pathlib.Path(usd).read_text()
    assert text.startswith("#usda 1.0") and "SphereLight" in text
    rig = __import__("json").loads(pathlib.Path(js).read_text())
    assert 0 < len(rig["lights"]) <= 16, len(rig["lights"])
    with pytest.raises(pyrolight.UsageError):
        pyrolight.light_rig(EXAMPLE, tmp_path / "none.usda", max_lights=0)


def test_a_lit_frame_renders_any_view_as_render_does():
    lit = pyrolight.Frame(EXAMPLE, overrides=SMALL)
    assert lit.lighting_stats["illumination"] > 0
    views = [
        {},
        {"camera.position": [5.5, -1.0, 2.0], "camera.fov": 30.0},
        {"camera.resolution": [32, 24], "render.spp": 2, "camera.look_at": [2.0, 2.5, 1.2]},
    ]
    for view in views:
        seen = lit.render(overrides=view)
        fresh = pyrolight.render(EXAMPLE, overrides={**SMALL, **view})
        for name in fresh.aovs:
            assert np.array_equal(seen.aovs[name], fresh.aovs[name]), (view, name)
    turned = lit.render(camera={"position": [2.0, 5.5, 1.5]}, resolution=[40, 30], spp=1)
    assert turned.beauty.shape == (30, 40, 4)
    with pytest.raises(pyrolight.UsageError, match="light"):
        lit.render(overrides={"volume.density_scale": 8})
    with pytest.raises(pyrolight.SceneError):
        lit.render(camera={"fov": -3})
    # After a refused view the frame still renders.
    assert np.array_equal(lit.render().beauty, lit.render().beauty)


def test_a_lit_frame_needs_the_hierarchy():
    with pytest.raises(pyrolight.UsageError, match="lgh"):
        pyrolight.Frame(EXAMPLE, overrides={**SMALL, "render.method": "pathtrace"})


def test_grids_from_memory_render_as_the_file_they_came_from():
    grids = pyrolight.read_grids(CACHE)
    assert {"density", "flame"} <= set(grids)
    d = grids["density"]
    assert d["values"].dtype == np.float32 and d["mask"].shape == d["values"].shape
    # The file's Mantaflow metadata places it by cell centres; arrays carry no such metadata.
    image = pyrolight.render(EXAMPLE, grids=grids, overrides={**SMALL, "volume.voxel_centers": "cell"})
    from_file = pyrolight.render(EXAMPLE, overrides=SMALL)
    for name in from_file.aovs:
        assert np.array_equal(image.aovs[name], from_file.aovs[name]), name
    lit = pyrolight.Frame(EXAMPLE, grids=grids, overrides={**SMALL, "volume.voxel_centers": "cell"})
    assert np.array_equal(lit.render().beauty, from_file.beauty)


def ball(n=24):
    x = (np.indices((n, n, n)).astype(np.float32) - (n - 1) / 2) / (n / 2)
    r = np.sqrt((x**2).sum(axis=0))
    return np.clip(1.0 - r, 0.0, None).astype(np.float32)


def test_dense_arrays_render_with_their_matrix_and_are_checked_as_a_file():
    density = ball()
    m = np.diag([0.1, 0.1, 0.1, 1.0])
    m[:3, 3] = [-1.2, -1.2, -1.2]
    scene = {
        "camera": {"position": [0.0, -5.0, 0.0], "look_at": [0.0, 0.0, 0.0], "up": [0, 0, 1], "resolution": [32, 24]},
        "volume": {"density_scale": 4.0},
        "render": {"spp": 2},
    }
    grids = {"density": (density, m), "flame": (density * 2.0, m)}
    image = pyrolight.render(scene, grids=grids)
    # A frame lit once takes them as render does (the dict scene names no volume.path).
    assert np.array_equal(pyrolight.Frame(scene, grids=grids).render().beauty, image.beauty)
    assert image.emission.max() > 0 and image.beauty[..., 3].max() > 0.5
    # Moved by its matrix, the smoke leaves the view.
    moved = m.copy()
    moved[:3, 3] += [10.0, 0.0, 0.0]
    away = pyrolight.render(scene, grids={"density": (density, moved), "flame": (density * 2.0, moved)})
    assert away.beauty.max() == 0.0
    # A mask keeps only the voxels it marks: half the ball.
    mask = np.zeros(density.shape, dtype=bool)
    mask[:12] = True
    half = pyrolight.render(scene, grids={"density": (density, m, mask), "flame": (density * 2.0, m, mask)})
    assert 0 < half.emission.sum() < image.emission.sum()
    bad = density.copy()
    bad[3, 3, 3] = np.nan
    with pytest.raises(pyrolight.InputError, match="density"):
        pyrolight.render(scene, grids={"density": (bad, m), "flame": (density, m)})
    with pytest.raises(pyrolight.InputError, match="density"):
        pyrolight.render(scene, grids={"density": (-density, m), "flame": (density, m)})
    with pytest.raises(ValueError):
        pyrolight.render(scene, grids={"density": (density[0], m)})


def test_render_frames_is_the_cli_batch(tmp_path):
    for f in (16, 17):
        shutil.copy(CACHE, tmp_path / f"explosion.{f:04d}.vdb")
    scene = tomllib.loads(EXAMPLE.read_text())
    scene["volume"]["path"] = str(tmp_path / "explosion.{frame:04}.vdb")
    seen = []
    pyrolight.render_frames(
        scene, tmp_path / "o.{frame:04}.exr", frames="16-17", overrides={**SMALL, "output.half": False},
        progress=lambda f, stage: seen.append(stage),
    )
    single = pyrolight.render(EXAMPLE, overrides=SMALL)
    for f in (16, 17):
        assert np.array_equal(pyrolight.read_exr(tmp_path / f"o.{f:04d}.exr"), single.rgb)
        assert (tmp_path / f"o.{f:04d}.png").exists()
    assert any(s.startswith("frame 17 (2/2): ") for s in seen), seen[-3:]
    (tmp_path / "explosion.0017.vdb").write_bytes(b"not a vdb")
    with pytest.raises(pyrolight.FramesFailedError) as e:
        pyrolight.render_frames(scene, tmp_path / "p.{frame:04}.exr", frames="16-18", overrides=SMALL)
    assert "17" in str(e.value) and (tmp_path / "p.0016.exr").exists()
