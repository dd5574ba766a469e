"""The README's demo: Blender (the bpy module) renders the generated demo volume with the
installed extension, to a multilayer EXR with its passes and a PNG; and, where the shared
data has it, the room fire among its room's walls, composited over Cycles
(demo-out/cellcast_scene.png, the picture of the README's first render and the manual's "Volumes in a scene").

Run by tools/demo.sh with a Blender environment's Python:
    <venv>/bin/python tools/demo.py ZIP OUT_DIR
It installs the extension zip the way a user does, into a sandboxed user directory
(BLENDER_USER_RESOURCES, set by demo.sh), adds Add > Volume Mesh, and renders with F12's
operator. The EXR is read back with OpenEXR to list the passes it holds.
"""

import os
import sys

import bpy  # first: it puts Blender's own modules on the path

import OpenEXR
from mathutils import Vector

ADDON = "bl_ext.user_default.cellcast"
WIDTH, HEIGHT = 640, 480


def install(zip_path):
    bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default", enable_on_install=True)
    if ADDON not in bpy.context.preferences.addons:
        sys.exit(f"demo: the extension did not enable ({ADDON})")


def dark_world():
    """A World whose surface (what Cellcast puts behind the volume, as Cycles would) is a
    dark grey: its Background node where it has one (Blender 5 worlds always do), else its
    colour."""
    world = bpy.data.worlds.new("World")
    world.color = (0.02, 0.02, 0.025)
    if world.node_tree is not None:
        world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.02, 0.02, 0.025, 1.0)
    return world


def build_scene():
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "CELLCAST"
    scene.render.resolution_x, scene.render.resolution_y = WIDTH, HEIGHT
    scene.render.resolution_percentage = 100
    # Over a dark world colour, so the PNG reads the same in every viewer.
    scene.render.film_transparent = False
    scene.world = dark_world()
    view_layer = scene.view_layers[0]
    view_layer.use_pass_z = True
    view_layer.cellcast.use_pass_cells = True
    bpy.ops.cellcast.add_demo_volume(resolution=32)
    bpy.ops.cellcast.transfer_function_preset(preset="VIRIDIS")
    bpy.ops.cellcast.faithful_colours()  # the colour map's colours, not AgX's
    camera_data = bpy.data.cameras.new("Camera")
    camera_data.lens = 40.0
    camera = bpy.data.objects.new("Camera", camera_data)
    camera.location = (3.2, -3.6, 2.4)
    # Aim the camera's -Z at the volume's centre, +Y up.
    camera.rotation_euler = (Vector((0.0, 0.0, 0.0)) - camera.location).to_track_quat("-Z", "Y").to_euler()
    scene.collection.objects.link(camera)
    scene.camera = camera
    return scene


def render(scene, out_dir):
    settings = scene.render.image_settings
    if bpy.app.version >= (5, 0, 0):
        settings.media_type = "MULTI_LAYER_IMAGE"  # 5.0+: chosen before the file format
    settings.file_format = "OPEN_EXR_MULTILAYER"
    settings.color_depth = "32"
    exr = os.path.join(out_dir, "cellcast_demo.exr")
    scene.render.filepath = exr
    bpy.ops.render.render(write_still=True)
    if bpy.app.version >= (5, 0, 0):
        settings.media_type = "IMAGE"
    settings.file_format = "PNG"
    png = os.path.join(out_dir, "cellcast_demo.png")
    bpy.data.images["Render Result"].save_render(filepath=png, scene=scene)
    return exr, png


FIRE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "shared", "data", "real", "fire_ug.vtu")
# The room fire's domain is its room, 6 x 2.5 x 2.4 (z up): walls just outside it, the front
# and the ceiling open, and a box standing in the room beside the fire.
ROOM_WALLS = {
    "Floor": ((-0.5, -1.0, -0.1), (6.5, 3.0, -0.02)),
    "Back Wall": ((-0.5, 2.52, -0.1), (6.5, 2.6, 2.6)),
    "Left Wall": ((-0.1, -1.0, -0.1), (-0.02, 2.6, 2.6)),
    "Right Wall": ((6.02, -1.0, -0.1), (6.1, 2.6, 2.6)),
    "Crate": ((3.6, 0.5, 0.0), (4.3, 1.1, 0.7)),
}


def add_box(scene, name, low, high, material):
    (x0, y0, z0), (x1, y1, z1) = low, high
    corners = [(x, y, z) for z in (z0, z1) for y in (y0, y1) for x in (x0, x1)]
    faces = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(corners, [], faces)
    mesh.materials.append(material)
    scene.collection.objects.link(bpy.data.objects.new(name, mesh))


def render_fire_scene(out_dir):
    """The room fire in its room, composited over Cycles: the walls and the crate hide the
    fire behind them and show through it."""
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "CELLCAST"
    scene.render.resolution_x, scene.render.resolution_y = 960, 540
    scene.render.film_transparent = False
    scene.world = dark_world()
    bpy.ops.cellcast.import_volume(filepath=FIRE, frame_camera=False)  # placed below
    fire = bpy.context.object
    fire.cellcast.field = "t"
    bpy.ops.cellcast.transfer_function_preset(preset="INFERNO")
    bpy.ops.cellcast.opacity_preset(preset="RAMP")  # the room's air at ambient clear, the plume seen
    fire.cellcast.density = 10.0  # optical depth across the room's mean chord (4 V / S) at full opacity
    fire.cellcast.legend_title, fire.cellcast.legend_units = "Temperature", "K"
    fire.cellcast.legend_orientation = "VERTICAL"
    scene.cellcast.samples = 16  # adaptive: the silhouettes and the walls' cuts anti-aliased
    material = bpy.data.materials.new("Plaster")
    if material.node_tree is None:  # 4.x: a new material has no nodes until asked
        material.use_nodes = True
    material.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (0.3, 0.29, 0.27, 1.0)
    for name, (low, high) in ROOM_WALLS.items():
        add_box(scene, name, low, high, material)
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
    sun.data.energy = 2.0
    sun.rotation_euler = (0.7, 0.2, 0.4)
    scene.collection.objects.link(sun)
    camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    camera.data.lens = 24.0
    camera.location = (1.0, -5.5, 3.4)
    camera.rotation_euler = (Vector((3.2, 1.3, 0.9)) - camera.location).to_track_quat("-Z", "Y").to_euler()
    scene.collection.objects.link(camera)
    scene.camera = camera
    bpy.ops.cellcast.composite_surfaces(engine="CYCLES")
    scene.cellcast.surface_scene.cycles.samples = 32
    settings = scene.render.image_settings
    if bpy.app.version >= (5, 0, 0):
        settings.media_type = "IMAGE"
    settings.file_format = "PNG"
    png = os.path.join(out_dir, "cellcast_scene.png")
    scene.render.filepath = png
    bpy.ops.render.render(write_still=True)
    return png


def main():
    zip_path, out_dir = sys.argv[1], os.path.abspath(sys.argv[2])
    os.makedirs(out_dir, exist_ok=True)
    install(zip_path)
    scene = build_scene()
    exr, png = render(scene, out_dir)
    with OpenEXR.File(exr, separate_channels=True) as f:
        channels = sorted(name for part in f.parts for name in part.channels)
    obj = bpy.data.objects["Volume Mesh"]
    print(f"demo: Blender {bpy.app.version_string}, {len(obj.data.polygons)} boundary faces")
    print(f"demo: wrote {exr}")
    print(f"      channels: {', '.join(channels)}")
    print(f"demo: wrote {png}")
    if os.path.isfile(FIRE):
        print(f"demo: wrote {render_fire_scene(out_dir)}")
    else:
        print(f"demo: {FIRE} not found; the room-fire scene is skipped")
    sys.stdout.flush()
    # bpy can crash at interpreter exit with a Python RenderEngine registered: leave now.
    os._exit(0)


if __name__ == "__main__":
    main()
