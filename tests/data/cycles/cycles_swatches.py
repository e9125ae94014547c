# Measures Blender Cycles' blackbody colour: renders one emissive cube per temperature (a
# Principled Volume with Density 0, Blackbody Intensity 1, Temperature T: emission only) seen
# face-on by an orthographic camera, one image column per cube, and writes the pixels. Box
# filter 1 px (`pixel_filter_type`; the default Blackman-Harris would mix neighbouring cubes).
#
#   blender -b --factory-startup --python tests/data/cycles/cycles_swatches.py -- TEMPS.csv OUT.exr [OUT.csv]
#
# TEMPS.csv: one temperature in Kelvin per line (header and # lines skipped). OUT.exr: an N×4
# float RGBA EXR (4 rows: Blender's smallest height), column i the radiance through cube i
# (1 m of emitting volume: the emission per metre, Cycles' E = σ·1e-6/π · T⁴ · c(T)).
# OUT.csv: T, R, G, B, the mean of each column, read back from the EXR.
#
# Made benches/peers/cycles_blackbody.csv (from benches/peers/cycles_blackbody_temps.csv;
# then benches/peers/cycles_blackbody_table.py) and swatches.exr beside it (from
# swatch_temps.csv). Deterministic with the box filter (16 samples suffice). Written for
# Blender 3.4 (Debian's blender 3.4.1); measurement only, never in CI.
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import cycles_setup  # noqa: E402

argv = sys.argv[sys.argv.index("--") + 1:]
# Absolute paths: Blender reads a relative output path against the .blend file's directory.
temps_path, exr_path = os.path.abspath(argv[0]), os.path.abspath(argv[1])
csv_path = os.path.abspath(argv[2]) if len(argv) > 2 else None
temps = []
for line in open(temps_path):
    line = line.strip()
    if not line or line.startswith("#"):
        continue
    try:
        temps.append(float(line.split(",")[0]))
    except ValueError:
        pass  # header
n = len(temps)
DENSITY = float(os.environ.get("SWATCH_DENSITY", "0"))  # 0: emission only

scene = cycles_setup.empty_scene()

for i, t in enumerate(temps):
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=(i, 0.0, 0.0))
    cube = bpy.context.active_object
    cube.scale = (1.0, 1.0, 4.0)  # the image is 4 pixels tall (Blender's minimum): every row sees 1 m
    mat = bpy.data.materials.new(f"swatch_{i}")
    mat.use_nodes = True
    nodes = mat.node_tree.nodes
    nodes.clear()
    out = nodes.new("ShaderNodeOutputMaterial")
    vol = nodes.new("ShaderNodeVolumePrincipled")
    vol.inputs["Density"].default_value = DENSITY
    vol.inputs["Blackbody Intensity"].default_value = 1.0
    vol.inputs["Temperature"].default_value = t
    vol.inputs["Absorption Color"].default_value = (0.0, 0.0, 0.0, 1.0)
    for attr in ("Density Attribute", "Color Attribute", "Temperature Attribute"):
        vol.inputs[attr].default_value = ""  # constant values, no attribute lookups
    mat.node_tree.links.new(vol.outputs["Volume"], out.inputs["Volume"])
    # Constant temperature: integrate analytically (homogeneous), not by stochastic ray marching.
    mat.cycles.homogeneous_volume = True
    cube.data.materials.append(mat)

cam_data = bpy.data.cameras.new("cam")
cam_data.type = "ORTHO"
cam_data.ortho_scale = float(n)
cam = bpy.data.objects.new("cam", cam_data)
scene.collection.objects.link(cam)
cam.location = ((n - 1) / 2.0, -10.0, 0.0)
cam.rotation_euler = (1.5707963267948966, 0.0, 0.0)
scene.camera = cam

# Emission only: the step rate is moot for these constant cubes.
cycles_setup.render_exr(scene, exr_path, n, 4, int(os.environ.get("SWATCH_SAMPLES", "16")))

if csv_path:
    img = bpy.data.images.load(exr_path)
    px = list(img.pixels)
    with open(csv_path, "w") as f:
        f.write("kelvin,r,g,b\n")
        for i, t in enumerate(temps):
            # The mean of the 4 rows of column i (each 1 m of emitting volume).
            r, g, b = (sum(px[4 * (row * n + i) + c] for row in range(4)) / 4.0 for c in range(3))
            f.write(f"{t!r},{r!r},{g!r},{b!r}\n")
print(f"cycles_swatches: {n} temperatures -> {exr_path}")
