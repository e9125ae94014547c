# Renders a Blender Mantaflow cache with Blender Cycles as pyrolight's tests/it/cycles.rs compares
# it: single scattering (volume bounces 0), box filter 1 px, view transform Standard, black
# world, no denoising. Material: Principled Volume, Density 1 × the `density` grid, Color 0.5
# grey (albedo 0.5), Absorption Color black, Blackbody Intensity 1, temperature from the
# `flame` grid with Blender's fluid flame mapping T = 1000 K · (1.5 + 1.5 · flame) where
# flame > 0.01, else 0. Camera at (2, −3.5, 1.5) looking along +Y (at (2, 2, 1.5)), up +Z,
# horizontal field of view 40°. The VDB's own transform places it (the Volume object is at
# the identity), so Blender puts voxel ijk at (ijk + ½) · voxel size.
#
#   blender -b --factory-startup -t 1 --python tests/data/cycles/render_frame.py -- \
#       ../shared/data/mantaflow64/explosion.0012.vdb tests/data/cycles/mantaflow64_0012.exr 64 48 16384
#   (arguments: cache, output, width, height, samples, [volume step rate 0.25], [seed 0]; the
#   committed image took 3.5 minutes on one core)
#
# Written for Blender 3.4 (Debian's blender 3.4.1); measurement only, never run in CI.
import os
import sys


sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import cycles_setup  # noqa: E402

argv = sys.argv[sys.argv.index("--") + 1:]
vdb_path, exr_path = os.path.abspath(argv[0]), os.path.abspath(argv[1])
width, height, samples = int(argv[2]), int(argv[3]), int(argv[4])
step_rate = float(argv[5]) if len(argv) > 5 else 0.25
seed = int(argv[6]) if len(argv) > 6 else 0

scene = cycles_setup.explosion_scene(vdb_path, density=1.0, albedo=0.5)

cycles_setup.render_exr(scene, exr_path, width, height, samples, seed=seed, step_rate=step_rate, color_mode="RGB")
print(f"render_frame: {vdb_path} -> {exr_path} ({width}x{height}, {samples} samples, step rate {step_rate}, seed {seed})")
