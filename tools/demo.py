"""The README's demo: Blender (the bpy module) renders the generated demo volume with the
installed extension, to a multilayer EXR with its passes and a PNG.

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


def build_scene():
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "CELLCAST"
    scene.render.resolution_x, scene.render.resolution_y = WIDTH, HEIGHT
    scene.render.resolution_percentage = 100
    # Over a dark world colour, so the PNG reads the same in every viewer.
    scene.render.film_transparent = False
    scene.world = bpy.data.worlds.new("World")
    scene.world.color = (0.02, 0.02, 0.025)
    view_layer = scene.view_layers[0]
    view_layer.use_pass_z = True
    view_layer.cellcast.use_pass_cells = True
    bpy.ops.cellcast.add_demo_volume(resolution=32)
    bpy.ops.cellcast.transfer_function_preset(preset='VIRIDIS')
    camera_data = bpy.data.cameras.new("Camera")
    camera_data.lens = 40.0
    camera = bpy.data.objects.new("Camera", camera_data)
    camera.location = (3.2, -3.6, 2.4)
    # Aim the camera's -Z at the volume's centre, +Y up.
    camera.rotation_euler = (Vector((0.0, 0.0, 0.0)) - camera.location).to_track_quat('-Z', 'Y').to_euler()
    scene.collection.objects.link(camera)
    scene.camera = camera
    return scene


def render(scene, out_dir):
    settings = scene.render.image_settings
    if bpy.app.version >= (5, 0, 0):
        settings.media_type = 'MULTI_LAYER_IMAGE'  # 5.0+: chosen before the file format
    settings.file_format = 'OPEN_EXR_MULTILAYER'
    settings.color_depth = '32'
    exr = os.path.join(out_dir, "cellcast_demo.exr")
    scene.render.filepath = exr
    bpy.ops.render.render(write_still=True)
    if bpy.app.version >= (5, 0, 0):
        settings.media_type = 'IMAGE'
    settings.file_format = 'PNG'
    png = os.path.join(out_dir, "cellcast_demo.png")
    bpy.data.images["Render Result"].save_render(filepath=png, scene=scene)
    return exr, png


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
    sys.stdout.flush()
    # bpy can crash at interpreter exit with a Python RenderEngine registered: leave now.
    os._exit(0)


if __name__ == "__main__":
    main()
