"""pyrolight for Blender: render, bake and rig a Volume object or a fluid domain with pyrolight.

A panel in Object properties (on a Volume object, or a mesh with a Fluid domain modifier) reads
what Blender already knows — the cache path and frame, the object's transform, the scene camera
at each frame, the Principled Volume's density, colour and blackbody intensity, the domain's
flame mapping, the resolution and the frame range — into a pyrolight scene, and runs:

- **Render Frame**: the frame to an EXR (every AOV) and a PNG, loaded as an Image;
- **Render Animation**: the frame range, one EXR per frame, with Blender's progress;
- **Bake**: the lit smoke (`pyrolight bake`) as a VDB sequence, loaded as a new Volume object
  with the README's Cycles material wired (Cycles and EEVEE render it with the set);
- **Light Rig**: the fire as keyed point lights (`pyrolight lights --usd`, its JSON).

It uses the Python module `pyrolight` where it imports (Preferences: the folder holding the
package, e.g. the repository's `python/` after `maturin develop`), else the CLI (Preferences:
its path). Written for Blender 3.4 (Debian's blender 3.4.1, the tested client).
"""

bl_info = {
    "name": "pyrolight",
    "author": "pyrolight",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "Properties > Object > pyrolight",
    "description": "Render, bake and rig explosion caches with pyrolight (Lighting Grid Hierarchy)",
    "category": "Render",
}

import contextlib
import json
import math
import os
import re
import subprocess
import sys
import tempfile

import bpy

HERE = os.path.dirname(os.path.abspath(__file__))


# --- Where pyrolight is -----------------------------------------------------------------------


def prefs():
    addon = bpy.context.preferences.addons.get(__name__)
    return addon.preferences if addon else None


def module():
    """The `pyrolight` module, or None (then the CLI is used)."""
    p = prefs()
    folder = bpy.path.abspath(p.module_path) if p and p.module_path else os.path.join(HERE, "..")
    if folder and os.path.isdir(folder) and folder not in sys.path:
        sys.path.insert(0, folder)
    try:
        import pyrolight

        return pyrolight
    except ImportError:
        return None


def cli_path():
    """The CLI: the preferences' path, else `$PYROLIGHT_CLI`, else this repository's release
    build, else `pyrolight` on the PATH."""
    p = prefs()
    for path in (
        bpy.path.abspath(p.cli_path) if p and p.cli_path else "",
        os.environ.get("PYROLIGHT_CLI", ""),
        os.path.join(HERE, "..", "..", "target", "release", "pyrolight"),
    ):
        if path and os.path.exists(path):
            return path
    return "pyrolight"


# --- The scene Blender describes ----------------------------------------------------------------


def fluid_domain(obj):
    return next((m for m in obj.modifiers if m.type == "FLUID" and m.fluid_type == "DOMAIN"), None)


def cache_of(obj, frame):
    """The cache path (with a `{frame:04}` pattern for a sequence) and the cache's frame."""
    domain = fluid_domain(obj)
    if domain is not None:
        settings = domain.domain_settings
        folder = bpy.path.abspath(settings.cache_directory)
        return os.path.join(folder, "data", "fluid_data_{frame:04}.vdb"), frame
    data = obj.data
    path = bpy.path.abspath(data.filepath)
    if not data.is_sequence:
        return path, None
    # Blender's sequence: scene frame `frame_start` shows the file numbered 1 (+ the offset).
    n = frame - data.frame_start + 1
    d = max(1, data.frame_duration)
    mode = data.sequence_mode
    if mode == "EXTEND":
        n = min(max(n, 1), d)
    elif mode == "REPEAT":
        n = (n - 1) % d + 1
    elif mode == "PING_PONG":
        period = max(1, 2 * d - 2)
        k = (n - 1) % period
        n = k + 1 if k < d else period - k + 1
    name = os.path.basename(path)
    digits = list(re.finditer(r"\d+", name))
    if not digits:
        return path, None
    last = digits[-1]
    pattern = name[: last.start()] + "{frame:0%d}" % len(last.group()) + name[last.end():]
    return os.path.join(os.path.dirname(path), pattern), n + data.frame_offset


def principled_volume(obj):
    """The Principled Volume node feeding the material output's volume, if any."""
    mats = [s.material for s in obj.material_slots if s.material] or list(getattr(obj.data, "materials", []) or [])
    for mat in mats:
        if not (mat and mat.use_nodes):
            continue
        for node in mat.node_tree.nodes:
            if node.bl_idname == "ShaderNodeVolumePrincipled":
                return node
    return None


def camera_of(scene, frame):
    """The `[camera]` table of the scene camera at `frame` (horizontal field of view)."""
    cam = scene.camera
    if cam is None:
        raise RuntimeError("the scene has no camera")
    scene.frame_set(frame)
    m = cam.matrix_world
    position = m.translation
    forward = -(m.to_3x3().col[2])
    up = m.to_3x3().col[1]
    r = scene.render
    width = int(r.resolution_x * r.resolution_percentage / 100)
    height = int(r.resolution_y * r.resolution_percentage / 100)
    aspect = (width * r.pixel_aspect_x) / (height * r.pixel_aspect_y)
    data = cam.data
    fit = data.sensor_fit
    if fit == "AUTO":
        fit = "HORIZONTAL" if aspect >= 1.0 else "VERTICAL"
    if fit == "HORIZONTAL":
        half = math.atan(data.sensor_width / (2.0 * data.lens))
    else:
        sensor = data.sensor_height if data.sensor_fit == "VERTICAL" else data.sensor_width
        half = math.atan(math.tan(math.atan(sensor / (2.0 * data.lens))) * aspect)
    return {
        "position": list(position),
        "look_at": list(position + forward),
        "up": list(up),
        "fov": math.degrees(2.0 * half),
        "resolution": [width, height],
        "pixel_aspect": r.pixel_aspect_x / r.pixel_aspect_y,
    }


def scene_of(context, obj, frame):
    """The pyrolight scene (a dict of its tables) of `obj` at scene frame `frame`, and the
    cache's frame (None for a single file)."""
    scene = context.scene
    settings = scene.pyrolight
    path, cache_frame = cache_of(obj, frame)
    m = obj.matrix_world
    volume = {
        "path": path,
        "transform": {"matrix": [list(row) for row in m]},
        "density_scale": 1.0,
        "albedo": [1.0, 1.0, 1.0],
    }
    emission = {"intensity": 1.0}
    node = principled_volume(obj)
    if node is not None:
        inputs = node.inputs
        volume["density_scale"] = float(inputs["Density"].default_value)
        volume["albedo"] = [float(c) for c in inputs["Color"].default_value[:3]]
        emission["intensity"] = float(inputs["Blackbody Intensity"].default_value)
        density_attribute = inputs["Density Attribute"].default_value
        if density_attribute:
            volume.setdefault("grids", {})["density"] = density_attribute
        temperature = inputs["Temperature Attribute"].default_value
        if settings.kelvin_source == "MATERIAL" and temperature and not inputs["Temperature"].is_linked:
            # Cycles reads that grid in kelvin.
            volume.setdefault("grids", {})["temperature"] = temperature
            emission["kelvin"] = {"mode": "linear", "grid": "temperature", "scale": 1.0}
    domain = fluid_domain(obj)
    if domain is not None:
        d = domain.domain_settings
        emission.setdefault("kelvin", {"mode": "blender_flame", "ignition": d.flame_ignition, "max": d.flame_max_temp})
    volume["emission"] = emission
    r = scene.render
    out = {
        "camera": camera_of(scene, frame),
        "volume": volume,
        "lighting": {"bounces": settings.bounces},
        "render": {"spp": settings.spp},
        "motion_blur": {"fps": r.fps / r.fps_base},
        "output": {"exposure": scene.view_settings.exposure},
    }
    return out, cache_frame


def output_path(context, obj, suffix):
    folder = bpy.path.abspath(context.scene.pyrolight.output_dir)
    os.makedirs(folder, exist_ok=True)
    return os.path.join(folder, f"{bpy.path.clean_name(obj.name)}{suffix}")


# --- Running pyrolight --------------------------------------------------------------------------


def run_cli(args, scene):
    """The CLI on `scene` written as a temporary TOML file (in the scene's own table order)."""
    with tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False) as f:
        f.write(toml_text(scene))
    try:
        r = subprocess.run([cli_path(), args[0], f.name, *args[1:]], capture_output=True, text=True)
    finally:
        os.unlink(f.name)
    if r.returncode != 0:
        raise RuntimeError(f"pyrolight {args[0]} (exit {r.returncode}): {r.stderr.strip()}")


def toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(float(v)) if isinstance(v, float) else str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(v)


def toml_text(scene):
    lines = []
    for table, keys in scene.items():
        lines.append(f"[{table}]")
        lines += [f"{k} = {toml_value(v)}" for k, v in keys.items()]
    return "\n".join(lines) + "\n"


def render_frame(context, obj, frame, exr):
    scene, cache_frame = scene_of(context, obj, frame)
    pl = module()
    if pl is not None:
        pl.render(scene, frame=cache_frame).write(exr)
    else:
        extra = ["--frames", str(cache_frame)] if cache_frame is not None else []
        run_cli(["render", "-q", "-o", exr, *extra], scene)


@contextlib.contextmanager
def frame_range_job(context, steps):
    """Blender's progress over `steps` around a job over the frame range, and the scene's
    current frame put back after it (`camera_of` sets each frame it reads)."""
    scene, wm = context.scene, context.window_manager
    current = scene.frame_current
    wm.progress_begin(0, steps)
    try:
        yield wm
    finally:
        wm.progress_end()
        scene.frame_set(current)


def load_image(path):
    name = os.path.basename(path)
    image = bpy.data.images.get(name)
    if image is not None and bpy.path.abspath(image.filepath) == path:
        image.reload()
        return image
    return bpy.data.images.load(path, check_existing=False)


class PYROLIGHT_OT_render_frame(bpy.types.Operator):
    """Render the current frame with pyrolight and load it as an Image"""

    bl_idname = "pyrolight.render_frame"
    bl_label = "Render Frame"

    def execute(self, context):
        obj, frame = context.object, context.scene.frame_current
        exr = output_path(context, obj, f".{frame:04d}.exr")
        try:
            render_frame(context, obj, frame, exr)
        except Exception as e:  # pyrolight's errors name the file, grid and frame
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        image = load_image(exr)
        self.report({"INFO"}, f"pyrolight: wrote {exr}")
        context.scene.pyrolight.last_image = image.name
        return {"FINISHED"}


def write_camera_file(context, obj, frames):
    """The scene camera at each of `frames` as a pyrolight camera file (README, "A moving
    camera"), beside the renders; its path."""
    entries = []
    for f in frames:
        c = camera_of(context.scene, f)
        entries.append({"frame": f, "position": c["position"], "look_at": c["look_at"], "up": c["up"], "fov": c["fov"]})
    path = output_path(context, obj, "_camera.json")
    with open(path, "w") as out:
        json.dump({"frames": entries}, out, indent=1)
    return path


def cache_offset(obj, frames):
    """Cache frame − scene frame where it is the same over `frames` (a fluid domain, a Volume
    sequence played straight), else None (a single file, or a repeating or ping-pong sequence)."""
    if fluid_domain(obj) is not None:
        return 0
    offsets = {cache_of(obj, f)[1] - f for f in frames} if obj.data.is_sequence else {None}
    return offsets.pop() if len(offsets) == 1 and None not in offsets else None


class PYROLIGHT_OT_render_animation(bpy.types.Operator):
    """Render the scene's frame range with pyrolight, one EXR per frame: a cache sequence as one
    frame batch (the hierarchy's levels fixed for the shot, the camera per frame)"""

    bl_idname = "pyrolight.render_animation"
    bl_label = "Render Animation"

    def execute(self, context):
        scene, obj = context.scene, context.object
        frames = range(scene.frame_start, scene.frame_end + 1, scene.frame_step)
        offset = cache_offset(obj, frames)
        pl = module()
        try:
            with frame_range_job(context, len(frames)) as wm:
                if offset is not None:
                    self.batch(context, obj, frames, offset, pl, wm)
                else:
                    for i, frame in enumerate(frames):
                        render_frame(context, obj, frame, output_path(context, obj, f".{frame:04d}.exr"))
                        wm.progress_update(i + 1)
        except Exception as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        self.report({"INFO"}, f"pyrolight: rendered {len(frames)} frames")
        return {"FINISHED"}

    @staticmethod
    def batch(context, obj, frames, offset, pl, wm):
        s, _ = scene_of(context, obj, frames[0])
        s["camera"]["file"] = write_camera_file(context, obj, frames)
        spec = f"{frames[0]}-{frames[-1]}x{frames.step}"
        output = output_path(context, obj, ".{frame:04}.exr")

        def progress(fraction, stage):
            m = re.match(r"frame -?\d+ \((\d+)/\d+\)", stage)
            if m:
                wm.progress_update(int(m.group(1)) - 1 + fraction)

        if pl is not None:
            pl.render_frames(s, output, frames=spec, frame_offset=offset, progress=progress)
        else:
            run_cli(["render", "-q", "-o", output, "--frames", spec, "--frame-offset", str(offset)], s)


def baked_material(scene_dict):
    """The README's Cycles material for a bake: Principled Volume at the scene's density, Color
    and Absorption Color black, `scatter` as Emission Color at strength 1, the fire's blackbody
    emission from the flame mapping as before."""
    v = scene_dict["volume"]
    mat = bpy.data.materials.new("pyrolight baked")
    mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    nodes.clear()
    out = nodes.new("ShaderNodeOutputMaterial")
    vol = nodes.new("ShaderNodeVolumePrincipled")
    vol.inputs["Density"].default_value = v["density_scale"]
    vol.inputs["Density Attribute"].default_value = v.get("grids", {}).get("density", "density")
    vol.inputs["Color"].default_value = (0.0, 0.0, 0.0, 1.0)
    vol.inputs["Absorption Color"].default_value = (0.0, 0.0, 0.0, 1.0)
    vol.inputs["Emission Strength"].default_value = 1.0
    vol.inputs["Blackbody Intensity"].default_value = v["emission"]["intensity"]
    vol.inputs["Temperature Attribute"].default_value = ""
    scatter = nodes.new("ShaderNodeAttribute")
    scatter.attribute_name = "scatter"
    links.new(scatter.outputs["Color"], vol.inputs["Emission Color"])
    kelvin = v["emission"].get("kelvin", {"mode": "blender_flame"})
    if kelvin.get("mode") == "blender_flame":
        ignition, top = kelvin.get("ignition", 1.5), kelvin.get("max", 3.0)
        flame = nodes.new("ShaderNodeAttribute")
        flame.attribute_name = "flame"
        burning = nodes.new("ShaderNodeMath")
        burning.operation = "GREATER_THAN"
        burning.inputs[1].default_value = 0.01
        k = nodes.new("ShaderNodeMath")
        k.operation = "MULTIPLY_ADD"  # T = 1000 K · (ignition + (max − ignition) · flame)
        k.inputs[1].default_value = 1000.0 * (top - ignition)
        k.inputs[2].default_value = 1000.0 * ignition
        gated = nodes.new("ShaderNodeMath")
        gated.operation = "MULTIPLY"
        links.new(flame.outputs["Fac"], burning.inputs[0])
        links.new(flame.outputs["Fac"], k.inputs[0])
        links.new(burning.outputs["Value"], gated.inputs[0])
        links.new(k.outputs["Value"], gated.inputs[1])
        links.new(gated.outputs["Value"], vol.inputs["Temperature"])
    else:
        vol.inputs["Temperature Attribute"].default_value = v.get("grids", {}).get("temperature", "temperature")
    links.new(vol.outputs["Volume"], out.inputs["Volume"])
    mat.cycles.volume_interpolation = "LINEAR"
    return mat


def bake_one(pl, scene, output, cache_frame):
    if pl is not None:
        pl.bake(scene, output, frames=cache_frame)
    else:
        extra = ["--frames", str(cache_frame)] if cache_frame is not None else []
        run_cli(["bake", "-q", "-o", output, *extra], scene)


class PYROLIGHT_OT_bake(bpy.types.Operator):
    """Bake pyrolight's lighting of the smoke over the frame range into a VDB sequence, loaded as
    a new Volume object with the Cycles material wired"""

    bl_idname = "pyrolight.bake"
    bl_label = "Bake"

    def execute(self, context):
        scene, obj = context.scene, context.object
        frames = list(range(scene.frame_start, scene.frame_end + 1))
        pl = module()
        try:
            with frame_range_job(context, len(frames)) as wm:
                for i, frame in enumerate(frames):
                    s, cache_frame = scene_of(context, obj, frame)
                    target = output_path(context, obj, f"_baked.{frame:04d}.vdb")
                    if cache_frame is None:
                        bake_one(pl, s, target, None)
                    else:
                        # A sequence's frame is baked under the cache's number, then named after
                        # the scene frame (the baked sequence starts where the scene's range does).
                        pattern = output_path(context, obj, "_baked.{frame:04}.vdb")
                        bake_one(pl, s, pattern, cache_frame)
                        os.replace(pattern.format(frame=cache_frame), target)
                    wm.progress_update(i + 1)
        except Exception as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        first = output_path(context, obj, f"_baked.{frames[0]:04d}.vdb")
        volume = bpy.data.volumes.new(f"{obj.name} baked")
        volume.filepath = first
        volume.is_sequence = len(frames) > 1
        volume.frame_start = frames[0]
        volume.frame_duration = len(frames)
        volume.frame_offset = frames[0] - 1
        volume.materials.append(baked_material(s))
        baked = bpy.data.objects.new(f"{obj.name} baked", volume)
        baked.matrix_world = obj.matrix_world
        scene.collection.objects.link(baked)
        self.report({"INFO"}, f"pyrolight: baked {len(frames)} frames into {baked.name}")
        return {"FINISHED"}


class PYROLIGHT_OT_light_rig(bpy.types.Operator):
    """Make the fire a rig of keyed point lights (pyrolight's light rig) to light the set"""

    bl_idname = "pyrolight.light_rig"
    bl_label = "Light Rig"

    def execute(self, context):
        scene, obj = context.scene, context.object
        settings = scene.pyrolight
        s, cache_frame = scene_of(context, obj, scene.frame_current)
        usd = output_path(context, obj, "_rig.usda")
        frames = None
        if cache_frame is not None:
            offset = cache_frame - scene.frame_current
            frames = f"{scene.frame_start + offset}-{scene.frame_end + offset}"
        try:
            pl = module()
            if pl is not None:
                pl.light_rig(s, usd, frames=frames, max_lights=settings.max_lights)
            else:
                extra = ["--frames", frames] if frames else []
                run_cli(["lights", "--usd", usd, "--max-lights", str(settings.max_lights), *extra], s)
        except Exception as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        rig = json.load(open(os.path.splitext(usd)[0] + ".json"))
        collection = bpy.data.collections.new(f"{obj.name} rig")
        scene.collection.children.link(collection)
        offset = 0 if cache_frame is None else scene.frame_current - cache_frame
        for light in rig["lights"]:
            data = bpy.data.lights.new(light["name"], "POINT")
            # A radius of 0: a Blender point light with a radius dims the surfaces near it.
            data.shadow_soft_size = 0.0
            lamp = bpy.data.objects.new(light["name"], data)
            collection.objects.link(lamp)
            for f, p, i in zip(rig["frames"], light["position"], light["intensity"]):
                m = max(i)
                lamp.location = p
                data.color = [c / m for c in i] if m > 0 else [1.0, 1.0, 1.0]
                data.energy = 4.0 * math.pi * m  # W: a point light of radiant intensity I
                lamp.keyframe_insert("location", frame=f + offset)
                data.keyframe_insert("color", frame=f + offset)
                data.keyframe_insert("energy", frame=f + offset)
        self.report({"INFO"}, f"pyrolight: {len(rig['lights'])} lights in {collection.name}")
        return {"FINISHED"}


# --- Settings and the panel --------------------------------------------------------------------


class PyrolightPreferences(bpy.types.AddonPreferences):
    bl_idname = __name__
    module_path: bpy.props.StringProperty(
        name="Module folder", subtype="DIR_PATH", description="The folder holding the pyrolight package"
    )
    cli_path: bpy.props.StringProperty(
        name="CLI", subtype="FILE_PATH", description="The pyrolight executable, used where the module does not import"
    )

    def draw(self, context):
        self.layout.prop(self, "module_path")
        self.layout.prop(self, "cli_path")


class PyrolightSettings(bpy.types.PropertyGroup):
    output_dir: bpy.props.StringProperty(name="Output", subtype="DIR_PATH", default="//pyrolight/")
    spp: bpy.props.IntProperty(name="Samples", default=16, min=1, description="render.spp")
    bounces: bpy.props.IntProperty(name="Bounces", default=2, min=0, description="lighting.bounces")
    max_lights: bpy.props.IntProperty(name="Rig lights", default=256, min=8, description="The rig's budget")
    kelvin_source: bpy.props.EnumProperty(
        name="Kelvin",
        items=[
            ("PRESET", "Flame mapping", "The cache's flame → kelvin mapping (Blender's fluid: the domain's flame "
             "ignition and maximum temperature), as a material wired from the flame grid renders it"),
            ("MATERIAL", "Temperature Attribute", "The Principled Volume's Temperature Attribute grid, in kelvin"),
        ],
        default="PRESET",
    )
    last_image: bpy.props.StringProperty(name="Last image")


class PYROLIGHT_PT_panel(bpy.types.Panel):
    bl_label = "pyrolight"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "object"

    @classmethod
    def poll(cls, context):
        obj = context.object
        return obj is not None and (obj.type == "VOLUME" or fluid_domain(obj) is not None)

    def draw(self, context):
        settings, layout = context.scene.pyrolight, self.layout
        for prop in ("output_dir", "spp", "bounces", "kelvin_source", "max_lights"):
            layout.prop(settings, prop)
        row = layout.row()
        row.operator("pyrolight.render_frame")
        row.operator("pyrolight.render_animation")
        row = layout.row()
        row.operator("pyrolight.bake")
        row.operator("pyrolight.light_rig")
        layout.label(text="module" if module() is not None else f"CLI: {cli_path()}")


CLASSES = (
    PyrolightPreferences,
    PyrolightSettings,
    PYROLIGHT_OT_render_frame,
    PYROLIGHT_OT_render_animation,
    PYROLIGHT_OT_bake,
    PYROLIGHT_OT_light_rig,
    PYROLIGHT_PT_panel,
)


def register():
    for c in CLASSES:
        bpy.utils.register_class(c)
    bpy.types.Scene.pyrolight = bpy.props.PointerProperty(type=PyrolightSettings)


def unregister():
    del bpy.types.Scene.pyrolight
    for c in reversed(CLASSES):
        bpy.utils.unregister_class(c)
