"""The scene's view transform measured through Blender and inverted: the colours a volume
must have in scene-linear light for Blender's view transform (AgX, Filmic, any look,
exposure, gamma, white balance, curves) to show the colour map's own colours, so that the
surfaces composited under the volume keep the scene's view transform (Render Properties >
Cellcast > Exact Colour Maps).

Blender applies the view transform V to the whole composited picture, a colour x of scene
linear light showing as V(x). For each point t of a grid over the sRGB cube this solves
V(x) = S(t), S(t) what the Standard view transform shows of the colour whose sRGB encoding
is t, and a volume's colour c is replaced by x interpolated at the sRGB encoding of c.
V and S are measured, not modelled: a float image of linear colours saved through a scratch
scene holding the scene's display and view settings (Image.save_render, as F12's PNG is
written), as a 16-bit PNG read back unconverted. The solve is Levenberg-Marquardt at each
grid point, its Jacobian from finite differences measured alike, the colour parametrised as
x = SCALE * sinh(v) per channel: log-like for bright colours (AgX and Filmic reach white
some stops above 1), linear through 0, and signed (AgX works in a gamut wider than sRGB's, so
some saturated colours need a negative sRGB channel). Where V cannot reach S(t) at all (AgX
desaturates bright saturated colours) the solve ends at the least-squares nearest colour;
`reach_error` says how far that is.
"""

import dataclasses
import os
import tempfile
import threading

import numpy as np

# Grid points per axis of the sRGB cube: with 33, viridis under Filmic + Medium High Contrast
# is 0.33/255 off on average (6 at most, its brightest yellow); 17 gave 0.74 and inferno's
# bright end up to 22/255 off, interpolated across the edge of what Filmic can show
# (docs/MANUAL.md, Exact Colour Maps).
GRID = 33
SCALE = 2.0**-12  # x = SCALE * sinh(v): linear below about SCALE, logarithmic above
V_LIMIT = 18.0  # |x| up to SCALE * sinh(18), about 8000: past every view transform's white
STEP = 0.02  # the finite difference in v
ITERATIONS = 30
CONVERGED = 0.02 / 255.0  # a point this close to its target (display units) is done
GIVE_UP_DAMPING = 1e6  # a point whose steps keep failing (out of the view's reach) is left
# The coarse grid of colours the solve may start from (in v): 16^3 colours from about -2.7 to 33.
_COARSE_RANGE = (-10.0, 12.5)
_COARSE_POINTS = 16
_MEASURE_WIDTH = 256
_inverses = {}  # view_key -> ViewInverse: one measurement per view settings and session


@dataclasses.dataclass(frozen=True, eq=False)
class ViewInverse:
    """The inverse of one scene's view transform: the linear colour to give (sRGB-encoded,
    where the inverse is nearly linear in the grid's colours: Standard's own is the identity)
    on a GRID^3 grid of sRGB-encoded colours, and how far from the target its measured view
    came (display units, 0 to 1)."""

    encoded: np.ndarray  # (GRID, GRID, GRID, 3): the colours to give, through signed_encode
    reach_error: np.ndarray  # (GRID, GRID, GRID): |V(x) - S(t)|, Euclidean

    def linear(self, rgb):
        """(..., 3) scene-linear colours to give for the (..., 3) scene-linear colours `rgb`
        to show under the view transform as the Standard view shows them (clipped to 0..1
        as Standard clips them)."""
        return signed_decode(_trilinear(self.encoded, rgb)).astype(np.float32)

    def reach(self, rgb):
        """(...) how far (display units, 0 to 1) the view comes from showing each of the
        (..., 3) scene-linear colours `rgb` as Standard does, at best."""
        return _trilinear(self.reach_error[..., None], rgb)[..., 0]


def _trilinear(table, rgb):
    """`table` (GRID, GRID, GRID, k) interpolated at the sRGB encodings of `rgb` (..., 3)
    clipped to 0..1; in float32, the corners gathered from the flattened table (a 1920 x 1080
    image in about a second on two busy cores)."""
    cell = srgb_encode(np.clip(np.asarray(rgb, dtype=np.float32), 0.0, 1.0)) * np.float32(GRID - 1)
    low = np.minimum(cell.astype(np.intp), GRID - 2)
    f = cell - low
    flat = table.reshape(-1, table.shape[-1]).astype(np.float32)
    base = (low[..., 0] * GRID + low[..., 1]) * GRID + low[..., 2]
    sides = [(1.0 - f[..., k], f[..., k].copy()) for k in range(3)]  # (low, high) weights, contiguous
    out = np.zeros((*rgb.shape[:-1], table.shape[-1]), dtype=np.float32)
    for i, j, k in np.ndindex(2, 2, 2):
        weight = sides[0][i] * sides[1][j] * sides[2][k]
        out += weight[..., None] * flat[base + ((i * GRID + j) * GRID + k)]
    return out


def srgb_encode(linear):
    """The sRGB transfer function (IEC 61966-2-1) of linear values in 0..1."""
    return np.where(linear <= 0.0031308, 12.92 * linear, 1.055 * np.power(linear, 1.0 / 2.4) - 0.055)


def srgb_decode(encoded):
    """The inverse of srgb_encode."""
    return np.where(encoded <= 0.04045, encoded / 12.92, np.power((encoded + 0.055) / 1.055, 2.4))


def signed_encode(linear):
    """srgb_encode for any value: odd, and past 1 by the same formula."""
    return np.sign(linear) * srgb_encode(np.abs(linear))


def signed_decode(encoded):
    return np.sign(encoded) * srgb_decode(np.abs(encoded))


def view_inverse(scene):
    """The ViewInverse of `scene`'s display and view settings, measured on first use and
    kept for the session; None where it is not measured yet and this is not Blender's main
    thread. The measure adds and removes a scratch scene and images, which only the main
    thread may do (a render thread changing bpy.data while the window draws it can crash
    Blender): F12 in a window renders in a thread of its own and takes the measure made
    when the settings last changed (colour_management.measure_on_change, the import, the
    panel's button, the viewport's draw); a background render (blender -b) renders on the
    main thread and measures there."""
    key = view_key(scene)
    if key not in _inverses:
        if threading.current_thread() is not threading.main_thread():
            return None
        _inverses[key] = _solve(scene)
    return _inverses[key]


def is_measured(scene):
    return view_key(scene) in _inverses


def view_key(scene):
    """What of `scene` decides its view transform: the display device, every setting of
    its view settings, and the curves' points when curves are on."""
    view = scene.view_settings
    settings = tuple((name, _value(getattr(view, name))) for name in _view_setting_names(view))
    curves = ()
    if view.use_curve_mapping:
        mapping = view.curve_mapping
        curves = (
            tuple(mapping.black_level),
            tuple(mapping.white_level),
            tuple(tuple((tuple(p.location), p.handle_type) for p in curve.points) for curve in mapping.curves),
        )
    return (scene.display_settings.display_device, settings, curves)


def _value(value):
    return tuple(value) if hasattr(value, "__len__") and not isinstance(value, str) else value


def _view_setting_names(view):
    """The writable settings of ColorManagedViewSettings, the view transform first (a look
    exists only for its view transform); this Blender's own list (white balance came in 4.3)."""
    names = [
        p.identifier
        for p in view.bl_rna.properties
        if not p.is_readonly and p.type != "POINTER" and p.identifier not in ("rna_type", "view_transform")
    ]
    return ["view_transform", *names]


def _solve(scene):
    grid = np.linspace(0.0, 1.0, GRID)
    encoded = np.stack(np.meshgrid(grid, grid, grid, indexing="ij"), axis=-1).reshape(-1, 3)
    with _Measurer(scene) as measure:
        target = measure(srgb_decode(encoded), standard=True)
        v = _starts(measure, target)
        shown, jacobian = _shown_and_jacobian(measure, v)
        cost = np.sum((shown - target) ** 2, axis=1)
        damping = np.full(len(v), 1e-2)
        for _ in range(ITERATIONS):
            # Only the points still moving are measured again: most are done in a few steps.
            active = np.flatnonzero((cost > CONVERGED**2) & (damping < GIVE_UP_DAMPING))
            if not len(active):
                break
            residual = shown[active] - target[active]
            jac = jacobian[active]
            jtj = np.einsum("nik,nil->nkl", jac, jac)
            scale = np.maximum(np.trace(jtj, axis1=1, axis2=2) / 3.0, 1e-8)
            system = jtj + (damping[active] * scale)[:, None, None] * np.eye(3)
            step = np.linalg.solve(system, np.einsum("nik,ni->nk", jac, residual)[..., None])[..., 0]
            trial = np.clip(v[active] - step, -V_LIMIT, V_LIMIT)
            trial_shown, trial_jacobian = _shown_and_jacobian(measure, trial)
            trial_cost = np.sum((trial_shown - target[active]) ** 2, axis=1)
            better = trial_cost < cost[active]
            kept = active[better]
            v[kept], shown[kept], jacobian[kept], cost[kept] = (
                trial[better],
                trial_shown[better],
                trial_jacobian[better],
                trial_cost[better],
            )
            damping[active] = np.where(better, damping[active] / 3.0, damping[active] * 4.0)
    shape = (GRID, GRID, GRID)
    return ViewInverse(signed_encode(SCALE * np.sinh(v)).reshape(*shape, 3), np.sqrt(cost).reshape(shape))


def _starts(measure, target):
    """Where the solve starts for each target (n, 3): the better of two guesses, so that it
    starts near the right answer, not where a clipped channel gives it no slope to follow.
    One inverts the view along its neutral axis channel by channel (exact for a view that
    treats channels alike, as Standard with exposure and gamma does); the other is the
    nearest of a coarse grid of colours measured through the view (for views that mix
    channels, as AgX does)."""
    axis = np.linspace(0.0, V_LIMIT, 2049)  # from black: a negative grey shows as black
    neutral = measure(np.repeat(SCALE * np.sinh(axis)[:, None], 3, axis=1))
    by_channel = np.stack([_first_reaching(neutral[:, k], axis, target[:, k]) for k in range(3)], axis=1)
    coarse_axis = np.linspace(*_COARSE_RANGE, _COARSE_POINTS)
    coarse = np.stack(np.meshgrid(coarse_axis, coarse_axis, coarse_axis, indexing="ij"), axis=-1).reshape(-1, 3)
    coarse_shown = measure(SCALE * np.sinh(coarse))
    # |t - c|^2 = |t|^2 + |c|^2 - 2 t.c: the distances as matrix products, 2048 targets at a time
    squares = np.sum(coarse_shown**2, axis=1)
    best = np.concatenate(
        [
            (squares[None, :] - 2.0 * (chunk @ coarse_shown.T)).argmin(axis=1)
            for chunk in np.split(target, range(2048, len(target), 2048))
        ]
    )
    nearest = coarse[best]
    nearest_cost = np.sum((coarse_shown[best] - target) ** 2, axis=1)
    by_channel_cost = np.sum((measure(SCALE * np.sinh(by_channel)) - target) ** 2, axis=1)
    return np.where((by_channel_cost <= nearest_cost)[:, None], by_channel, nearest)


def _first_reaching(shown, axis, wanted):
    """The least `axis` value at which the measured curve `shown` (over `axis`, rising)
    reaches each `wanted` value, linear between samples: past a view's white every larger
    colour shows the same, and the least keeps the grid's answers close to each other."""
    rising = np.maximum.accumulate(shown)  # a view's neutral axis may dip: keep it monotone
    above = np.clip(np.searchsorted(rising, wanted), 1, len(axis) - 1)
    low, high = rising[above - 1], rising[above]
    f = np.clip((wanted - low) / np.maximum(high - low, 1e-12), 0.0, 1.0)
    return axis[above - 1] + f * (axis[above] - axis[above - 1])


def _shown_and_jacobian(measure, v):
    """What the view shows of SCALE * sinh(v) (n, 3) and its finite-difference Jacobian in v (n, 3, 3)."""
    n = len(v)
    points = np.concatenate([v] + [v + STEP * np.eye(3)[k] for k in range(3)])
    shown = measure(SCALE * np.sinh(points)).reshape(4, n, 3)
    jacobian = np.stack([(shown[k + 1] - shown[0]) / STEP for k in range(3)], axis=-1)
    return shown[0], jacobian


class _Measurer:
    """measure(linear (n, 3), standard=False) -> (n, 3) display values in 0..1 of `scene`'s
    view settings (or the Standard view's on its display), through Blender's own
    colour management; its scratch scene and folder are removed on exit."""

    def __init__(self, scene):
        self.source = scene

    def __enter__(self):
        import bpy  # here: the inverse itself is numpy only (the preview's worker applies it)

        self.bpy = bpy
        self.folder = tempfile.TemporaryDirectory(prefix="cellcast_view_")
        self.scene = bpy.data.scenes.new("Cellcast View Measure")
        settings = self.scene.render.image_settings
        settings.file_format = "PNG"
        settings.color_mode = "RGB"
        settings.color_depth = "16"
        self.scene.render.dither_intensity = 0.0  # dither would add noise to the measure
        self.scene.display_settings.display_device = self.source.display_settings.display_device
        return self

    def __exit__(self, *exc):
        self.bpy.data.scenes.remove(self.scene)
        self.folder.cleanup()

    def _copy_view(self, standard):
        source, view = self.source.view_settings, self.scene.view_settings
        if standard:
            view.view_transform, view.look = "Standard", "None"
            view.exposure, view.gamma, view.use_curve_mapping = 0.0, 1.0, False
            for name in _view_setting_names(source):
                if name.startswith("use_") and name != "use_curve_mapping":
                    setattr(view, name, False)  # white balance, HDR...: off, as in a new Standard scene
            return
        for name in _view_setting_names(source):
            setattr(view, name, getattr(source, name))
        if source.use_curve_mapping:
            _copy_curves(source.curve_mapping, view.curve_mapping)

    def __call__(self, linear, standard=False):
        bpy = self.bpy
        self._copy_view(standard)
        n = len(linear)
        height = -(-n // _MEASURE_WIDTH)
        pixels = np.ones((height * _MEASURE_WIDTH, 4), dtype=np.float32)
        pixels[:n, :3] = linear
        image = bpy.data.images.new("Cellcast View Measure", _MEASURE_WIDTH, height, float_buffer=True)
        path = os.path.join(self.folder.name, "measure.png")
        try:
            image.pixels.foreach_set(pixels.ravel())
            image.save_render(path, scene=self.scene)
        finally:
            bpy.data.images.remove(image)
        saved = bpy.data.images.load(path)
        try:
            saved.colorspace_settings.name = "Non-Color"  # the PNG's values as written
            values = np.empty(len(saved.pixels), dtype=np.float32)
            saved.pixels.foreach_get(values)
        finally:
            bpy.data.images.remove(saved)
        return values.reshape(-1, 4)[:n, :3].astype(np.float64)


def _copy_curves(source, target):
    target.black_level, target.white_level = source.black_level, source.white_level
    for source_curve, target_curve in zip(source.curves, target.curves):
        points = target_curve.points
        while len(points) < len(source_curve.points):
            points.new(0.5, 0.5)
        while len(points) > len(source_curve.points):
            points.remove(points[-1])
        for source_point, point in zip(source_curve.points, points):
            point.location, point.handle_type = source_point.location, source_point.handle_type
    target.update()
