"""The module inside Blender's Python: `blender -b --python-exit-code 1 --python in_blender.py --
PYTHON_DIR` (python/run-tests runs it where Debian's blender is installed). It imports the package
beside Blender's own OpenVDB and OpenEXR, renders the bundled example, checks the image against
the CLI's bit for bit, and loads it as a Blender image. Any failure raises, and Blender exits 1."""

import os
import pathlib
import subprocess
import sys
import tempfile

python_dir = pathlib.Path(sys.argv[sys.argv.index("--") + 1])
sys.path.insert(0, str(python_dir))

import bpy  # noqa: E402
import numpy as np  # noqa: E402

import pyrolight  # noqa: E402

repo = python_dir.parent
example = repo / "scenes" / "example.toml"
cli = os.environ.get("PYROLIGHT_CLI", str(repo / "target" / "release" / "pyrolight"))
over = {"camera.resolution": [64, 48], "render.spp": 4, "output.half": False}

image = pyrolight.render(example, overrides=over)
with tempfile.TemporaryDirectory() as tmp:
    exr = pathlib.Path(tmp) / "cli.exr"
    sets = [a for k, v in over.items() for a in ("--set", f"{k}={pyrolight._toml_value(v)}")]
    subprocess.run([cli, "render", str(example), "-q", "-o", str(exr), *sets], check=True)
    if not np.array_equal(pyrolight.read_exr(exr), image.rgb):
        raise SystemExit("in Blender: the module's image differs from the CLI's")

# As a Blender image (bottom row first, as Blender stores pixels).
b = bpy.data.images.new("pyrolight", width=image.width, height=image.height, float_buffer=True, alpha=True)
b.pixels.foreach_set(np.ascontiguousarray(image.beauty[::-1]).ravel())
if abs(sum(b.pixels[:]) - float(image.beauty.sum())) > 1e-3 * float(image.beauty.sum()):
    raise SystemExit("in Blender: the image's pixels did not load")
print(f"in Blender {bpy.app.version_string}: pyrolight {pyrolight.__version__} rendered {image} as the CLI does")
