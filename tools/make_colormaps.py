"""Generate volume_object/colormap_data.py from matplotlib's own colour map tables.

Blender's ColorRamp holds at most 32 elements and interpolates linearly in scene-linear RGB.
For each map this places up to 32 stops on the table's 256 entries where that interpolation
needs them (the placement minimising the largest error, by dynamic programming), then gives
each stop the colour that minimises the largest error of the ramp through them (not the
table's colour there: a straight line through a curve is closest off its ends), channel by
channel as a linear programme, moving stops to neighbouring entries while that helps. Stops
are stored as sRGB floats, since the ramp keeps float colours and 8-bit ones would cost up
to half a level. About ten minutes on 2 cores.

    .venv/bin/python tools/make_colormaps.py   # matplotlib and scipy are in .venv, not in Blender
"""

from pathlib import Path

import matplotlib
import numpy as np
from matplotlib import colormaps
from scipy.optimize import linprog

OUT = Path(__file__).resolve().parents[1] / "volume_object" / "colormap_data.py"
MAX_STOPS = 32
# (preset key, label, matplotlib name, family)
MAPS = [
    ("VIRIDIS", "Viridis", "viridis", "perceptually uniform"),
    ("MAGMA", "Magma", "magma", "perceptually uniform"),
    ("INFERNO", "Inferno", "inferno", "perceptually uniform"),
    ("PLASMA", "Plasma", "plasma", "perceptually uniform"),
    ("CIVIDIS", "Cividis", "cividis", "perceptually uniform"),
    ("COOLWARM", "Coolwarm", "coolwarm", "diverging"),
    ("RDBU", "RdBu", "RdBu", "diverging"),
    ("SPECTRAL", "Spectral", "Spectral", "diverging"),
    ("TWILIGHT", "Twilight", "twilight", "cyclic"),
    ("TWILIGHT_SHIFTED", "Twilight Shifted", "twilight_shifted", "cyclic"),
    ("GREYSCALE", "Greyscale", "gray", "sequential"),
]


def srgb_to_linear(c):
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(c):
    c = np.clip(c, 0.0, 1.0)
    return np.where(c <= 0.0031308, c * 12.92, 1.055 * c ** (1 / 2.4) - 0.055)


def ramp_srgb(positions, stops_linear, t):
    """sRGB of Blender's linear ramp through the stops at `t`."""
    return linear_to_srgb(np.stack([np.interp(t, positions, stops_linear[:, k]) for k in range(3)], axis=-1))


def table(name):
    cmap = colormaps[name].resampled(256)
    return cmap(np.linspace(0.0, 1.0, 256))[:, :3]


def segment_errors(srgb):
    """(n, n) largest error (8-bit steps) over entries i..j of the ramp from entry i to j
    through the table's own colours: what the placement minimises."""
    n = len(srgb)
    linear = srgb_to_linear(srgb)
    errors = np.full((n, n), np.inf)
    for i in range(n):
        for j in range(i + 1, n):
            f = ((np.arange(i, j + 1) - i) / (j - i))[:, None]
            errors[i, j] = np.abs(linear_to_srgb(linear[i] * (1 - f) + linear[j] * f) - srgb[i : j + 1]).max() * 255
    return errors


def place_stops(errors):
    """The entries (first and last among them) of at most MAX_STOPS stops whose largest
    segment error is smallest, by dynamic programming over (stops used, last entry)."""
    n = errors.shape[0]
    best, previous = np.full((MAX_STOPS, n), np.inf), np.zeros((MAX_STOPS, n), dtype=int)
    best[0, 0] = 0.0
    for k in range(1, MAX_STOPS):
        for j in range(1, n):
            worst = np.maximum(best[k - 1, :j], errors[:j, j])
            previous[k, j] = int(np.argmin(worst))
            best[k, j] = worst[previous[k, j]]
    k = int(np.argmin(best[:, n - 1]))
    chosen = [n - 1]
    while chosen[-1] != 0:
        chosen.append(int(previous[k, chosen[-1]]))
        k -= 1
    return chosen[::-1]


def _channel_within(target, idx, tolerance):
    """Scene-linear stop values of one channel whose ramp stays within `tolerance` (sRGB)
    of `target` at every entry, or None: a feasibility linear programme (the sRGB curve is
    monotone, so the bounds per entry are linear ones)."""
    n, idx = len(target), np.asarray(idx)
    entries = np.arange(n)
    segment = np.clip(np.searchsorted(idx, entries, side="right") - 1, 0, len(idx) - 2)
    f = (entries - idx[segment]) / (idx[segment + 1] - idx[segment])
    weights = np.zeros((n, len(idx)))
    weights[entries, segment] = 1 - f
    weights[entries, segment + 1] += f
    low = srgb_to_linear(np.clip(target - tolerance, 0.0, 1.0))
    high = srgb_to_linear(np.clip(target + tolerance, 0.0, 1.0))
    found = linprog(
        np.zeros(len(idx)),
        A_ub=np.vstack([weights, -weights]),
        b_ub=np.concatenate([high, -low]),
        bounds=[(0.0, 1.0)] * len(idx),
        method="highs",
    )
    return found.x if found.status == 0 else None


def stop_colours(srgb, idx):
    """(scene-linear stop colours, largest error in 8-bit steps) minimising each channel's
    largest error, by bisection on the tolerance (to a thousandth of a step)."""
    channels, worst = [], 0.0
    for c in range(3):
        low, high = 0.0, 4.0 / 255
        while (values := _channel_within(srgb[:, c], idx, high)) is None:
            high *= 2
        while high - low > 1e-3 / 255:
            middle = 0.5 * (low + high)
            trial = _channel_within(srgb[:, c], idx, middle)
            low, high, values = (middle, high, values) if trial is None else (low, middle, trial)
        channels.append(values)
        worst = max(worst, high * 255)
    return np.stack(channels, axis=-1), worst


def choose_stops(srgb):
    """(entries, sRGB stop colours, largest error in 8-bit steps) of one map."""
    idx = place_stops(segment_errors(srgb))
    colours, error = stop_colours(srgb, idx)
    improved = True
    while improved:
        improved = False
        for k in range(1, len(idx) - 1):
            for step in (-2, -1, 1, 2):
                if idx[k - 1] < idx[k] + step < idx[k + 1]:
                    trial = idx[:k] + [idx[k] + step] + idx[k + 1 :]
                    trial_colours, trial_error = stop_colours(srgb, trial)
                    if trial_error < error - 1e-6:
                        idx, colours, error, improved = trial, trial_colours, trial_error, True
    stored = np.round(linear_to_srgb(colours), 6)
    t = np.linspace(0.0, 1.0, len(srgb))
    error = float(np.abs(ramp_srgb(t[idx], srgb_to_linear(stored), t) - srgb).max() * 255)
    return idx, stored, error


def main():
    lines = [
        '"""GENERATED by tools/make_colormaps.py from matplotlib %s\'s colour map tables; do not edit.'
        % matplotlib.__version__,
        "",
        "Each map: up to 32 stops (position, sRGB) placed on the table's 256 entries, coloured so",
        "that Blender's linear scene-linear ramp through them stays within the stated error (in",
        '8-bit steps) of the table."""',
        "",
        "COLORMAP_DATA = {",
    ]
    for key, label, name, family in MAPS:
        srgb = table(name)
        idx, colours, error = choose_stops(srgb)
        stops = ", ".join(f"({i / 255:.6f}, ({r:.6f}, {g:.6f}, {b:.6f}))" for i, (r, g, b) in zip(idx, colours))
        lines.append(f"    {key!r}: ({label!r}, {family!r}, {error:.3f}, [{stops}]),")
        print(f"{name}: {len(idx)} stops, max error {error:.3f}/255", flush=True)
    lines.append("}")
    OUT.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
