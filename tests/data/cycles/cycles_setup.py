# What every Cycles render of pyrolight's comparisons shares (imported by cycles_swatches.py and
# render_frame.py beside it, and by benches/peers/cycles_ladder.py): an empty scene, a black
# world, the explosion scene, and Cycles set up to be compared with pyrolight — CPU, single
# scattering unless asked (volume bounces 0), no denoising, no adaptive
# sampling, no clamping, box filter 1 px, view transform Standard, 32-bit float EXR output.
# Written for Blender 3.4 (Debian's blender 3.4.1).
import math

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


def explosion_scene(vdb_path, density=1.0, albedo=0.5):
    """A Blender Mantaflow cache as pyrolight renders it: a Volume object at the identity (the
    VDB's own transform places it, so Blender puts voxel ijk at (ijk + 1/2) * voxel size), a
    Principled Volume with Density `density` x the `density` grid, Color `albedo` grey,
    Absorption Color black, Blackbody Intensity 1 and the temperature from the `flame` grid with
    Blender's fluid flame mapping T = 1000 K * (1.5 + 1.5 * flame) where flame > 0.01, else 0;
    the camera at (2, -3.5, 1.5) looking along +Y, up +Z, horizontal field of view 40 degrees."""
    scene = empty_scene()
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
    vol.inputs["Color"].default_value = (albedo, albedo, albedo, 1.0)
    vol.inputs["Density"].default_value = density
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
    kelvin.operation = "MULTIPLY_ADD"  # flame * 1500 + 1500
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
    return scene


def render_exr(scene, exr_path, width, height, samples, seed=0, step_rate=1.0, color_mode="RGBA", volume_bounces=0):
    """Renders `scene` with Cycles to a float EXR (`color_mode` RGBA or RGB) at `exr_path`
    (absolute); `volume_bounces` N renders N + 1 scattering orders."""
    c = scene.cycles
    scene.render.engine = "CYCLES"
    c.device = "CPU"
    c.samples = samples
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.seed = seed
    c.max_bounces = max(1, volume_bounces)
    c.volume_bounces = volume_bounces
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
