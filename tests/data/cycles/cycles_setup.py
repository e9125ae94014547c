# What every Cycles render of pyrolight's comparisons shares (imported by cycles_swatches.py and
# render_frame.py beside it): an empty scene, a black world, and Cycles set up to be compared
# with pyrolight — CPU, single scattering (volume bounces 0), no denoising, no adaptive
# sampling, no clamping, box filter 1 px, view transform Standard, 32-bit float EXR output.
# Written for Blender 3.4 (Debian's blender 3.4.1).
import bpy


def empty_scene():
    scene = bpy.context.scene
    for o in list(bpy.data.objects):
        bpy.data.objects.remove(o, do_unlink=True)
    world = bpy.data.worlds.new("black")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.0, 0.0, 0.0, 1.0)
    scene.world = world
    return scene


def render_exr(scene, exr_path, width, height, samples, seed=0, step_rate=1.0, color_mode="RGBA"):
    """Renders `scene` with Cycles to a float EXR (`color_mode` RGBA or RGB) at `exr_path` (absolute)."""
    c = scene.cycles
    scene.render.engine = "CYCLES"
    c.device = "CPU"
    c.samples = samples
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.seed = seed
    c.max_bounces = 1
    c.volume_bounces = 0
    c.diffuse_bounces = 0
    c.glossy_bounces = 0
    c.transmission_bounces = 0
    c.transparent_max_bounces = 8
    c.volume_step_rate = step_rate
    c.volume_max_steps = 4096
    c.sample_clamp_direct = 0.0
    c.sample_clamp_indirect = 0.0
    c.pixel_filter_type = "BOX"  # not `filter_type`: bpy accepts that silently and ignores it
    c.filter_width = 1.0
    v = scene.view_settings
    v.view_transform = "Standard"
    v.look = "None"
    v.exposure = 0.0
    v.gamma = 1.0
    r = scene.render
    r.film_transparent = False
    r.resolution_x = width
    r.resolution_y = height
    r.resolution_percentage = 100
    r.image_settings.file_format = "OPEN_EXR"
    r.image_settings.color_mode = color_mode
    r.image_settings.color_depth = "32"
    r.image_settings.exr_codec = "ZIP"
    r.filepath = exr_path
    bpy.ops.render.render(write_still=True)
