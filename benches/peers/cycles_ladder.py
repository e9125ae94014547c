# Renders the evaluation frame with Blender Cycles over a ladder of samples per pixel, for
# benches/eval (issue 9): the same cache, camera and look as pyrolight's run (Principled Volume:
# density x scale, Color = albedo, Blackbody from the flame grid with Blender's flame mapping;
# black world, box filter 1 px, view transform Standard; scene built by
# tests/data/cycles/cycles_setup.py). Writes OUT/cycles_<spp>.exr per rung and OUT/times.json:
# {"blender": version, "rungs": [{"spp": n, "seconds": wall time of the render call}]}.
#
#   blender -b --factory-startup -t 2 --python benches/peers/cycles_ladder.py -- \
#       CACHE.vdb OUT_DIR WIDTH HEIGHT DENSITY ALBEDO VOLUME_BOUNCES STEP_RATE 1,4,16,64,256,1024,4096
#
# Written for Blender 3.4 (Debian's blender 3.4.1); measurement only, never run in CI. The
# seconds include Cycles' per-render scene sync (loading the VDB), as a user's frame does.
import json
import os
import sys
import time

import bpy

here = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(here, "..", "..", "tests", "data", "cycles"))
import cycles_setup  # noqa: E402

argv = sys.argv[sys.argv.index("--") + 1:]
vdb_path, out_dir = os.path.abspath(argv[0]), os.path.abspath(argv[1])
width, height = int(argv[2]), int(argv[3])
density, albedo, bounces, step_rate = float(argv[4]), float(argv[5]), int(argv[6]), float(argv[7])
ladder = [int(s) for s in argv[8].split(",")]
os.makedirs(out_dir, exist_ok=True)

scene = cycles_setup.explosion_scene(vdb_path, density=density, albedo=albedo)
rungs = []
for spp in ladder:
    start = time.time()
    path = os.path.join(out_dir, f"cycles_{spp}.exr")
    cycles_setup.render_exr(scene, path, width, height, spp, step_rate=step_rate, color_mode="RGB", volume_bounces=bounces)
    rungs.append({"spp": spp, "seconds": time.time() - start})
    print(f"cycles_ladder: {spp} spp in {rungs[-1]['seconds']:.1f} s -> {path}")
with open(os.path.join(out_dir, "times.json"), "w") as f:
    json.dump({"blender": bpy.app.version_string, "rungs": rungs}, f, indent=1)
