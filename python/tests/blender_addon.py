"""The Blender add-on, and through it the module, in Blender 3.4 (the package imported beside
Blender's own OpenVDB, TBB and OpenEXR): `blender -b --factory-startup --python-exit-code 1 --python
blender_addon.py -- PYTHON_DIR` (python/run-tests runs it). It builds the bundled example as an
artist would for Cycles (tests/data/cycles/cycles_setup.py: a Volume object loading the cache, a
Principled Volume of density 4 and colour 0.8 with the flame -> kelvin nodes, the camera where
the example's is), then checks the scene the add-on reads from it
and runs its four operators: Render Frame against the CLI's render of scenes/example.toml,
Render Animation, Bake (a new Volume object with the baked material), Light Rig (keyed lights)."""

import os
import pathlib
import sys
import tempfile

python_dir = pathlib.Path(sys.argv[sys.argv.index("--") + 1])
sys.path.insert(0, str(python_dir / "blender"))
sys.path.insert(0, str(python_dir))
sys.path.insert(0, str(python_dir.parent / "tests" / "data" / "cycles"))

import bpy  # noqa: E402
import cycles_setup  # noqa: E402

import pyrolight  # noqa: E402
import pyrolight_addon  # noqa: E402

repo = python_dir.parent
cache = repo / "scenes" / "explosion.0016.vdb"


def check(condition, what):
    if not condition:
        raise SystemExit(f"blender add-on: {what}")


pyrolight_addon.register()
# The example as an artist sets it up for Cycles (the scene Cycles is compared in).
scene = cycles_setup.explosion_scene(str(cache), density=4.0, albedo=0.8)
fire, mat = bpy.data.objects["fire"], bpy.data.materials["fire"]
scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 64, 48, 100
scene.frame_start, scene.frame_end, scene.frame_current = 1, 2, 1

tmp = tempfile.mkdtemp()
settings = scene.pyrolight
settings.output_dir, settings.spp, settings.max_lights = tmp + "/", 4, 16
bpy.context.view_layer.objects.active = fire

# The scene the add-on reads.
s, cache_frame = pyrolight_addon.scene_of(bpy.context, fire, 1)
check(cache_frame is None and s["volume"]["path"] == str(cache), f"cache {s['volume']['path']}")
check(s["volume"]["density_scale"] == 4.0 and abs(s["volume"]["albedo"][0] - 0.8) < 1e-6, f"volume {s['volume']}")
c = s["camera"]
check(abs(c["fov"] - 40.0) < 1e-4 and c["resolution"] == [64, 48], f"camera {c}")
check(max(abs(a - b) for a, b in zip(c["look_at"], (2.0, -2.5, 1.5))) < 1e-5, f"look_at {c['look_at']}")
check(max(abs(a - b) for a, b in zip(c["up"], (0.0, 0.0, 1.0))) < 1e-5, f"up {c['up']}")

# Render Frame: the example's image (the same camera up to float rounding of the matrix).
check(bpy.ops.pyrolight.render_frame() == {"FINISHED"}, "Render Frame failed")
exr = os.path.join(tmp, "fire.0001.exr")
check(os.path.exists(exr) and settings.last_image in bpy.data.images, "no image loaded")
# Blender reads the EXR as a multilayer image: the AOVs are its passes (the compositor's Image
# node shows them).
scene.use_nodes = True
image_node = scene.node_tree.nodes.new("CompositorNodeImage")
image_node.image = bpy.data.images[settings.last_image]
passes = {o.name for o in image_node.outputs}
check(image_node.image.type == "MULTILAYER" and {"emission", "scattering", "multiple_scattering", "Depth"} <= passes,
      f"the image's passes: {image_node.image.type} {passes}")
reference = os.path.join(tmp, "example.exr")
pyrolight.render(repo / "scenes" / "example.toml", overrides={"camera.resolution": [64, 48], "render.spp": 4}).write(
    reference
)
m = pyrolight.compare(reference, exr)
check(m["rel_rmse_lum"] < 1e-3 and abs(m["mean_lum_ratio"] - 1.0) < 1e-3, f"against the example: {m}")

check(bpy.ops.pyrolight.render_animation() == {"FINISHED"}, "Render Animation failed")
check(all(os.path.exists(os.path.join(tmp, f"fire.{f:04d}.exr")) for f in (1, 2)), "animation frames missing")

# A cache sequence renders as one frame batch, the camera per frame from a camera file.
seq_dir = pathlib.Path(tmp) / "seq"
seq_dir.mkdir()
for f in (7, 8):
    (seq_dir / f"explosion.{f:04d}.vdb").write_bytes(cache.read_bytes())
seq = bpy.data.volumes.new("seq")
seq.filepath = str(seq_dir / "explosion.0007.vdb")
seq.is_sequence, seq.frame_start, seq.frame_duration, seq.frame_offset = True, 1, 2, 6
seq.materials.append(mat)
seq_obj = bpy.data.objects.new("seq", seq)
scene.collection.objects.link(seq_obj)
check(pyrolight_addon.cache_of(seq_obj, 2)[1] == 8 and pyrolight_addon.cache_offset(seq_obj, range(1, 3)) == 6,
      "sequence frames")
bpy.context.view_layer.objects.active = seq_obj
check(bpy.ops.pyrolight.render_animation() == {"FINISHED"}, "Render Animation of a sequence failed")
for f in (1, 2):
    m = pyrolight.compare(reference, os.path.join(tmp, f"seq.{f:04d}.exr"))
    check(m["rel_rmse_lum"] < 1e-3, f"sequence frame {f}: {m}")
check(os.path.exists(os.path.join(tmp, "seq_camera.json")), "no camera file")
bpy.context.view_layer.objects.active = fire

scene.frame_end = 1
check(bpy.ops.pyrolight.bake() == {"FINISHED"}, "Bake failed")
baked = bpy.data.objects.get("fire baked")
check(baked is not None and baked.type == "VOLUME", "no baked Volume object")
grids = {g["name"] for g in pyrolight.info(bpy.path.abspath(baked.data.filepath))}
check({"scatter", "density", "flame"} <= grids, f"baked grids {grids}")
baked_mat = baked.data.materials[0]
attrs = {n.attribute_name for n in baked_mat.node_tree.nodes if n.bl_idname == "ShaderNodeAttribute"}
check({"scatter", "flame"} <= attrs, f"baked material attributes {attrs}")

check(bpy.ops.pyrolight.light_rig() == {"FINISHED"}, "Light Rig failed")
rig = bpy.data.collections.get("fire rig")
check(rig is not None and 0 < len(rig.objects) <= 16, "no rig lights")
lamp = rig.objects[0]
check(lamp.type == "LIGHT" and lamp.data.energy > 0 and lamp.animation_data is not None, "rig lights not keyed")

# A fluid domain: its cache folder's data/fluid_data_####.vdb at the scene frame, its flame
# mapping (Blender's defaults, the preset's: the same image).
bpy.ops.mesh.primitive_cube_add(location=(0.0, 0.0, 0.0))
domain_obj = bpy.context.active_object
domain_obj.name = "domain"
bpy.ops.object.modifier_add(type="FLUID")
fluid = domain_obj.modifiers[-1]
fluid.fluid_type = "DOMAIN"
# A baked cache ("All"): Blender reads it, where a Replay cache would simulate into the folder
# on every frame change.
fluid.domain_settings.cache_type = "ALL"
cache_dir = pathlib.Path(tmp) / "fluid"
fluid.domain_settings.cache_directory = str(cache_dir)
(cache_dir / "data").mkdir(parents=True, exist_ok=True)
(cache_dir / "data" / "fluid_data_0001.vdb").write_bytes(cache.read_bytes())
domain_obj.data.materials.append(mat)
s_domain, domain_frame = pyrolight_addon.scene_of(bpy.context, domain_obj, 1)
check(s_domain["volume"]["path"].endswith("data/fluid_data_{frame:04}.vdb") and domain_frame == 1,
      f"fluid domain cache {s_domain['volume']['path']} {domain_frame}")
check(s_domain["volume"]["emission"]["kelvin"] == {"mode": "blender_flame", "ignition": 1.5, "max": 3.0},
      f"fluid domain kelvin {s_domain['volume']['emission']}")
scene.frame_current = 1
check(bpy.ops.pyrolight.render_frame() == {"FINISHED"}, "Render Frame of a fluid domain failed")
m_domain = pyrolight.compare(reference, os.path.join(tmp, "domain.0001.exr"))
check(m_domain["rel_rmse_lum"] < 1e-3, f"fluid domain: {m_domain}")
bpy.context.view_layer.objects.active = fire

# Where the module does not import, the add-on runs the CLI ($PYROLIGHT_CLI here).
pyrolight_addon.module = lambda: None
scene.frame_current = 1
os.remove(exr)
check(bpy.ops.pyrolight.render_frame() == {"FINISHED"}, "Render Frame through the CLI failed")
m_cli = pyrolight.compare(reference, exr)
check(m_cli["rel_rmse_lum"] < 1e-3, f"through the CLI: {m_cli}")

print(f"blender add-on: scene, Render Frame (lum rel RMSE {m['rel_rmse_lum']:.2e} against the example), "
      f"Render Animation (a file, a sequence), a fluid domain, Bake, Light Rig ({len(rig.objects)} lights), the CLI's Render Frame "
      f"in Blender {bpy.app.version_string}")
