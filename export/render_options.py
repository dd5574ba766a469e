"""The scene's Cellcast render settings as keyword arguments of `cellcast_core.render`:
one translation, shared by final renders and the viewport preview so the two match; and
the final render's sampling (anti-aliasing, the camera's depth of field), which the
preview leaves out to stay interactive."""

import cellcast_core


def render_threads(render):
    """The core's thread count from Blender's own setting (Render > Performance > Threads).

    `blender -t N` shows here too: while it is given, Blender reports threads_mode 'FIXED'
    and threads N whatever the scene says. 'AUTO' is 0, the core's every core."""
    return render.threads if render.threads_mode == "FIXED" else 0


def render_options(scene):
    """Keyword arguments of cellcast_core.render (besides mesh, camera, tf and progress).

    The settings' enum items are the core's names in capitals (ui/properties.py)."""
    settings = scene.cellcast
    method, interpolation = settings.method.lower(), settings.interpolation.lower()
    return {
        "method": method,
        "threads": render_threads(scene.render),
        "opacity_threshold": settings.opacity_threshold,
        "integration": settings.integration.lower(),
        # An interpolation the method does not take (the baselines interpolate between faces
        # only): None, the method's own default.
        "interpolation": interpolation
        if interpolation in cellcast_core.METHOD_CAPABILITIES[method]["interpolations"]
        else None,
    }


def sampling_options(scene, camera_object):
    """Keyword arguments of cellcast_core.render_scene for the final render's rays per pixel:
    the Sampling panel's samples and adaptivity, Film > Filter Size, and the camera's depth
    of field as Cycles takes it (aperture radius = focal length / (2 f-stop), the focus
    object's depth along the view axis or the focus distance; perspective cameras only: see
    depth_of_field_warning)."""
    settings = scene.cellcast
    options = {
        "samples": settings.samples,
        "filter_size": scene.render.filter_size,
        "adaptive": settings.use_adaptive_sampling,
    }
    lens = camera_lens(camera_object)
    if lens is not None:
        options["lens"] = lens
    return options


def camera_lens(camera_object):
    """The core's lens of a perspective camera with depth of field on, else None."""
    camera = camera_object.data
    dof = camera.dof
    if not dof.use_dof or camera.type != "PERSP":
        return None
    if dof.focus_object is not None:
        offset = dof.focus_object.matrix_world.translation - camera_object.matrix_world.translation
        axis = -camera_object.matrix_world.to_3x3().normalized().col[2]
        focus = abs(offset.dot(axis))
    else:
        focus = dof.focus_distance
    # Cycles' floor of the f-stop (blender/camera.cpp); the core needs a focus depth > 0.
    return {
        "radius": camera.lens * 1e-3 / (2.0 * max(dof.aperture_fstop, 1e-5)),
        "focus_distance": max(focus, 1e-5),
        "blades": dof.aperture_blades,
        "rotation": dof.aperture_rotation,
        "ratio": dof.aperture_ratio,
    }


def depth_of_field_warning(camera_object):
    """What a final render says of depth of field it does not render, or None."""
    camera = camera_object.data
    if camera.dof.use_dof and camera.type != "PERSP":
        return (
            f"Camera {camera_object.name!r}: Cellcast renders depth of field for perspective cameras only; "
            f"the volumes are sharp"
        )
    return None
