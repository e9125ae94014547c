# Renders a Blender Mantaflow cache with Blender Cycles as pyrolight's tests/cycles.rs compares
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
import math
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import cycles_setup  # noqa: E402

argv = sys.argv[sys.argv.index("--") + 1:]
vdb_path, exr_path = os.path.abspath(argv[0]), os.path.abspath(argv[1])
width, height, samples = int(argv[2]), int(argv[3]), int(argv[4])
step_rate = float(argv[5]) if len(argv) > 5 else 0.25
seed = int(argv[6]) if len(argv) > 6 else 0

scene = cycles_setup.empty_scene()

volume = bpy.data.volumes.new("cache")
volume.filepath = vdb_path
fire = bpy.data.objects.new("fire", volume)
scene.collection.objects.link(fire)

mat = bpy.data.materials.new("fire")
mat.use_nodes = True
nodes, links = mat.node_tree.nodes, mat.node_tree.links
nodes.clear()
out = nodes.new("ShaderNodeOutputMaterial")
vol = nodes.new("ShaderNodeVolumePrincipled")
vol.inputs["Color"].default_value = (0.5, 0.5, 0.5, 1.0)
vol.inputs["Density"].default_value = 1.0
vol.inputs["Density Attribute"].default_value = "density"
vol.inputs["Absorption Color"].default_value = (0.0, 0.0, 0.0, 1.0)
vol.inputs["Emission Strength"].default_value = 0.0
vol.inputs["Blackbody Intensity"].default_value = 1.0
vol.inputs["Temperature Attribute"].default_value = ""
flame = nodes.new("ShaderNodeAttribute")
flame.attribute_name = "flame"
burning = nodes.new("ShaderNodeMath")
burning.operation = "GREATER_THAN"
burning.inputs[1].default_value = 0.01
kelvin = nodes.new("ShaderNodeMath")
kelvin.operation = "MULTIPLY_ADD"  # flame · 1500 + 1500
kelvin.inputs[1].default_value = 1500.0
kelvin.inputs[2].default_value = 1500.0
gated = nodes.new("ShaderNodeMath")
gated.operation = "MULTIPLY"
links.new(flame.outputs["Fac"], burning.inputs[0])
links.new(flame.outputs["Fac"], kelvin.inputs[0])
links.new(burning.outputs["Value"], gated.inputs[0])
links.new(kelvin.outputs["Value"], gated.inputs[1])
links.new(gated.outputs["Value"], vol.inputs["Temperature"])
links.new(vol.outputs["Volume"], out.inputs["Volume"])
mat.cycles.volume_interpolation = "LINEAR"
volume.materials.append(mat)

cam_data = bpy.data.cameras.new("cam")
cam_data.sensor_fit = "HORIZONTAL"
cam_data.angle = math.radians(40.0)
cam = bpy.data.objects.new("cam", cam_data)
scene.collection.objects.link(cam)
cam.location = (2.0, -3.5, 1.5)
cam.rotation_euler = (math.pi / 2.0, 0.0, 0.0)  # looks along +Y, up +Z
scene.camera = cam

cycles_setup.render_exr(scene, exr_path, width, height, samples, seed=seed, step_rate=step_rate, color_mode="RGB")
print(f"render_frame: {vdb_path} -> {exr_path} ({width}x{height}, {samples} samples, step rate {step_rate}, seed {seed})")
