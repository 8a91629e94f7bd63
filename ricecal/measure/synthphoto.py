"""Synthetic front photos of piles of known angle, for testing the photo path.

:func:`synth_pile_photo` draws a pile of known angle. A simulated pile is drawn by
:func:`ricecal.measure.render.render_silhouette`; a measurement is drawn on its photo by
:func:`ricecal.measure.photo.annotate`.

Synthetic photos
----------------

The generator draws what the camera of the paper's AOR test sees: a conical pile of
white rice standing on the edge of a plate, in front of a backdrop. The pile's outline
is granular (many small ellipses, the grains, lie along and under the flanks) and its
inside is textured. Optional disturbances mimic a real photo: uneven lighting (linear
gradient, vignetting), Gaussian blur, sensor noise, JPEG artefacts, a cluttered backdrop
(random shapes away from the pile) and a camera rolled by a few degrees.

It serves the tests of :mod:`ricecal.measure.photo` (the angle must be recovered under each
disturbance) and ``ricecal synth``. All lengths are mm unless named ``_px``; the image is
an 8-bit grey (or BGR) array, row 0 at the top.
"""

from __future__ import annotations

import logging
import math
from dataclasses import asdict, dataclass

import cv2
import numpy as np

from ricecal.measure.imaging import camera_effects, jpeg_roundtrip
from ricecal.measure.render import LEVELS, SUBPIXEL_ONE, SUBPIXEL_SHIFT, subpixel

log = logging.getLogger(__name__)




@dataclass(frozen=True)
class SynthTruth:
    """What a synthetic photo shows, for checking a measurement.

    Parameters
    ----------
    angle_deg : float
        Angle of repose of the drawn cone, degrees.
    mm_per_px : float
        Image scale, mm per pixel.
    plate_row_px : float
        Row (pixel-centre coordinates) of the plate surface at the image's centre column.
    axis_col_px : float
        Column of the pile axis before the camera roll, px.
    tilt_deg : float
        Camera roll: the plate line descends to the right by this angle, degrees.
    polarity : str
        ``"bright"`` (pile brighter than the backdrop) or ``"dark"``.
    pile_height_mm, base_radius_mm : float
        Cone height and base radius, mm (grains add up to a grain thickness).
    """

    angle_deg: float
    mm_per_px: float
    plate_row_px: float
    axis_col_px: float
    tilt_deg: float
    polarity: str
    pile_height_mm: float
    base_radius_mm: float

    def to_dict(self) -> dict:
        """Plain-type dictionary (for JSON)."""
        return asdict(self)




def _draw_grain(img, x, y, half_len, half_wid, ang_deg, level, outline):
    centre, axes = subpixel(x, y), (max(1, int(round(half_len * SUBPIXEL_ONE))), max(1, int(round(half_wid * SUBPIXEL_ONE))))
    cv2.ellipse(img, centre, axes, ang_deg, 0, 360, float(level), -1, cv2.LINE_AA, SUBPIXEL_SHIFT)
    if outline is not None:
        cv2.ellipse(img, centre, axes, ang_deg, 0, 360, float(outline), 1, cv2.LINE_AA, SUBPIXEL_SHIFT)


def _clutter(img, rng, n, keep_out, plate_row, levels, view):
    """Draw ``n`` random shapes whose bounding circles avoid ``keep_out`` (x, y, radius)."""
    x0, y0, x1, y1 = view
    placed, tries = 0, 0
    while placed < n and tries < 200 * max(n, 1):
        tries += 1
        size = rng.uniform(0.04, 0.12) * (y1 - y0)
        cx, cy = rng.uniform(x0, x1), rng.uniform(y0, plate_row - size - 4)
        if any(math.hypot(cx - kx, cy - ky) < kr + size for kx, ky, kr in keep_out):
            continue
        level = rng.choice([levels["pile"], rng.uniform(0, 255), levels["plate"]])
        kind = rng.integers(4)
        if kind == 0:
            a = rng.uniform(0, 180)
            box = cv2.boxPoints(((cx, cy), (size * 1.4, size * rng.uniform(0.3, 1.0)), a))
            cv2.fillPoly(img, [np.round(box * SUBPIXEL_ONE).astype(np.int32)], float(level), cv2.LINE_AA, SUBPIXEL_SHIFT)
        elif kind == 1:
            cv2.circle(img, subpixel(cx, cy), int(size * 0.7 * SUBPIXEL_ONE), float(level), -1, cv2.LINE_AA, SUBPIXEL_SHIFT)
        elif kind == 2:
            a = rng.uniform(0, math.pi)
            p, q = (cx - size * math.cos(a), cy - size * math.sin(a)), (cx + size * math.cos(a), cy + size * math.sin(a))
            cv2.line(img, subpixel(*p), subpixel(*q), float(level), max(2, int(size / 8)), cv2.LINE_AA, SUBPIXEL_SHIFT)
        else:
            _draw_grain(img, cx, cy, size * 0.8, size * 0.35, rng.uniform(0, 180), level, None)
        keep_out.append((cx, cy, size))
        placed += 1


def synth_pile_photo(angle_deg: float = 35.0, *, width_px: int = 800, height_px: int = 600,
                     mm_per_px: float = 0.25, base_radius_mm: float = 55.0,
                     polarity: str = "bright", grain_mm: tuple[float, float] = (6.5, 2.2),
                     plate_thickness_mm: float = 5.0, plate_level: float | None = None,
                     below_level: float | None = None, tilt_deg: float = 0.0,
                     gradient: float = 0.0, vignetting: float = 0.0, noise_sigma: float = 0.0,
                     blur_sigma: float = 0.0, jpeg_quality: int | None = None,
                     clutter: int = 0, color: bool = False, seed: int = 0,
                     pile: bool = True, scattered: int = 0, scatter_reach_mm: float = 15.0, scatter_tilt_deg: float = 12.0,
                     grain_thickness_mm: float | None = None) -> tuple[np.ndarray, SynthTruth]:
    """Draw a front photo of a granular cone of known angle standing on a plate.

    Parameters
    ----------
    angle_deg : float
        Angle of repose of the cone, degrees (30-45 for rice).
    width_px, height_px : int
        Image size, px.
    mm_per_px : float
        Scale, mm per pixel.
    base_radius_mm : float
        Cone base radius, mm (a 40 g pile of white rice is about 55 mm).
    polarity : {"bright", "dark"}
        White rice on a dark cloth (``"bright"``) or a dark silhouette on a bright
        backdrop (``"dark"``).
    grain_mm : (float, float)
        Grain length and width, mm.
    plate_thickness_mm : float
        Visible thickness of the plate edge below the plate surface, mm.
    plate_level, below_level : float, optional
        Grey levels (0-255) of the plate edge and the table below it; defaults per
        polarity in :data:`LEVELS`.
    tilt_deg : float
        Camera roll, degrees; positive makes the plate line descend to the right.
    gradient : float
        Relative illumination change across the image (0.5: from 75 % to 125 %).
    vignetting : float
        Relative darkening in the corners (0.4: corners at 60 %).
    noise_sigma : float
        Standard deviation of additive Gaussian sensor noise, grey levels.
    blur_sigma : float
        Gaussian blur (defocus), px.
    jpeg_quality : int, optional
        If given, encode and decode as JPEG at this quality (1-100).
    clutter : int
        Number of random shapes drawn on the backdrop away from the pile.
    color : bool
        Return a 3-channel BGR image (slightly tinted) instead of grey.
    seed : int
        Seed of the random grains, clutter and noise.
    pile : bool
        Draw the pile (False gives the empty scene: backdrop and plate only).
    scattered : int
        Grains lying one deep on the plate around the pile, out to ``scatter_reach_mm``
        beyond its base (as a real pour leaves them): each rests on the plate surface, seen
        from the front at its distance along the view's axis, so it shows at most its
        thickness above the plate line.
    scatter_reach_mm : float
        How far beyond the base radius the scattered grains lie, mm.
    grain_thickness_mm : float, optional
        Height a grain lying on the plate shows, mm (default: the grain width).

    Returns
    -------
    image : numpy.ndarray
        (height_px, width_px) uint8, or (height_px, width_px, 3) if ``color``.
    truth : SynthTruth
        The drawn geometry.
    """
    if polarity not in LEVELS:
        raise ValueError(f"polarity must be 'bright' or 'dark', not {polarity!r}")
    rng = np.random.default_rng(seed)
    lv = dict(LEVELS[polarity])
    if plate_level is not None:
        lv["plate"] = float(plate_level)
    if below_level is not None:
        lv["below"] = float(below_level)
    # Canvas large enough to roll the camera and crop the centre.
    pad = int(math.ceil(0.5 * (math.hypot(width_px, height_px) - min(width_px, height_px)))) + 4
    cw, ch = width_px + 2 * pad, height_px + 2 * pad
    img = np.full((ch, cw), lv["background"], np.float32)
    cx = pad + 0.5 * (width_px - 1)
    plate_y = pad + 0.78 * height_px  # plate surface, continuous pixel-centre coordinate
    tan_a = math.tan(math.radians(angle_deg))
    r_px = base_radius_mm / mm_per_px
    h_px = r_px * tan_a
    g_len, g_wid = grain_mm[0] / mm_per_px / 2.0, grain_mm[1] / mm_per_px / 2.0
    keep_out = []
    if pile:
        apex = (cx, plate_y - h_px)
        tri = np.array([subpixel(cx - r_px, plate_y + 2), subpixel(*apex), subpixel(cx + r_px, plate_y + 2)], np.int32)
        cv2.fillPoly(img, [tri], lv["pile"] - 10.0, cv2.LINE_AA, SUBPIXEL_SHIFT)
        # Interior texture: grains of slightly varied shade with darker outlines.
        area = r_px * h_px
        n_in = int(area / (4 * g_len * g_wid) * 1.5)
        u, v = rng.random(n_in), rng.random(n_in)
        flip = u + v > 1
        u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
        xs = (cx - r_px) * (1 - u - v) + (cx + r_px) * u + cx * v  # barycentric in the triangle
        ys = plate_y * (1 - v) + (plate_y - h_px) * v
        inset = 1.2 * g_len
        for x, y in zip(xs, ys):
            if (plate_y - y) > (r_px - abs(x - cx)) * tan_a - inset / math.cos(math.radians(angle_deg)):
                continue
            shade = lv["pile"] + rng.normal(0, 8)
            outline = lv["pile"] + (-35 if polarity == "bright" else 25)
            _draw_grain(img, x, y, g_len, g_wid, rng.uniform(0, 180), shade, outline)
        # Surface grains: along both flanks, centres from the surface down to 1.2 widths deep.
        flank_len = math.hypot(r_px, h_px)
        n_s = int(6.0 * flank_len / g_wid)
        cos_a, sin_a = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
        for side in (-1.0, 1.0):
            s = rng.uniform(0, flank_len, n_s)
            depth = rng.uniform(0.2, 1.2, n_s) * g_wid
            # surface point, running from the toe (s=0) to the apex; inward normal
            px = cx + side * (r_px - s * cos_a)
            py = plate_y - s * sin_a
            nx, ny = -side * sin_a, cos_a
            tilt = rng.normal(0, 30, n_s)
            for k in range(n_s):
                x, y = px[k] + nx * depth[k], py[k] + ny * depth[k]
                ang = -side * angle_deg + tilt[k]
                if y + g_wid > plate_y:  # grains rest on the plate, they do not sink into it
                    y = plate_y - g_wid
                _draw_grain(img, x, y, g_len, g_wid, ang, lv["pile"] + rng.normal(0, 8),
                            lv["pile"] + (-35 if polarity == "bright" else 25))
        keep_out.append((cx - 0.5 * r_px, plate_y - 0.3 * h_px, 0.6 * r_px + 6 * g_len))
        keep_out.append((cx + 0.5 * r_px, plate_y - 0.3 * h_px, 0.6 * r_px + 6 * g_len))
        keep_out.append((cx, plate_y - 0.75 * h_px, 0.45 * h_px + 6 * g_len))
    if scattered:
        t_half = (grain_thickness_mm or grain_mm[1]) / mm_per_px / 2.0
        reach = scatter_reach_mm / mm_per_px
        for _ in range(int(scattered)):
            r = r_px + rng.uniform(-0.3, 1.0) * reach       # some lie on the toe itself
            x = cx + rng.choice([-1.0, 1.0]) * r * abs(math.cos(rng.uniform(0, math.pi / 2)))
            ang = rng.normal(0, scatter_tilt_deg)            # lying nearly flat, seen end-on or side-on
            half = g_len * rng.uniform(0.4, 1.0)             # foreshortened by its azimuth
            _draw_grain(img, x, plate_y - t_half, half, t_half, ang, lv["pile"] + rng.normal(0, 8),
                        lv["pile"] + (-35 if polarity == "bright" else 25))
    if clutter:
        _clutter(img, rng, clutter, keep_out, plate_y, lv, (pad, pad, pad + width_px, pad + height_px))
    # Plate edge and table, drawn last: nothing shows below the plate surface.
    t_px = plate_thickness_mm / mm_per_px
    plate = np.array([subpixel(-5, plate_y), subpixel(cw + 5, plate_y),
                      subpixel(cw + 5, plate_y + t_px), subpixel(-5, plate_y + t_px)], np.int32)
    cv2.fillPoly(img, [plate], lv["plate"], cv2.LINE_AA, SUBPIXEL_SHIFT)
    below = np.array([subpixel(-5, plate_y + t_px), subpixel(cw + 5, plate_y + t_px),
                      subpixel(cw + 5, ch + 5), subpixel(-5, ch + 5)], np.int32)
    cv2.fillPoly(img, [below], lv["below"], cv2.LINE_AA, SUBPIXEL_SHIFT)
    # Camera roll about the centre of the view, then crop the view.
    vc = (pad + 0.5 * (width_px - 1), pad + 0.5 * (height_px - 1))
    if tilt_deg:
        m = cv2.getRotationMatrix2D(vc, -tilt_deg, 1.0)
        img = cv2.warpAffine(img, m, (cw, ch), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    img = img[pad:pad + height_px, pad:pad + width_px]
    # Plate row at the centre column: the roll keeps the centre fixed.
    plate_row = (plate_y - vc[1]) / math.cos(math.radians(tilt_deg)) + 0.5 * (height_px - 1)
    out = camera_effects(img, rng, gradient=gradient, vignetting=vignetting, blur_sigma=blur_sigma,
                         noise_sigma=noise_sigma)
    if color:
        out = cv2.merge([np.clip(out * f, 0, 255).astype(np.uint8) for f in (0.92, 1.0, 1.05)])
    if jpeg_quality is not None:
        out = jpeg_roundtrip(out, jpeg_quality)
    truth = SynthTruth(angle_deg=float(angle_deg), mm_per_px=float(mm_per_px),
                       plate_row_px=float(plate_row), axis_col_px=float(cx - pad),
                       tilt_deg=float(tilt_deg), polarity=polarity,
                       pile_height_mm=float(h_px * mm_per_px), base_radius_mm=float(base_radius_mm))
    log.debug("synthetic pile photo: %s", truth)
    return out, truth
