"""Drawing a simulated pile as the recording's front camera sees it (orthographic silhouette).

:func:`render_silhouette` turns particles into a grey photo with a plate line, so that
:func:`ricecal.measure.photo.measure_photo` measures a simulated pile exactly as a photographed one.
"""

from __future__ import annotations

import logging
import math

import cv2
import numpy as np


log = logging.getLogger(__name__)

#: Fractional bits of the fixed-point pixel coordinates cv2 draws with (``shift``): 1/16 px.
SUBPIXEL_SHIFT = 4
#: One pixel in those fixed-point units.
SUBPIXEL_ONE = 1 << SUBPIXEL_SHIFT

#: Grey levels (backdrop, pile, plate edge, table below the plate) per polarity.
LEVELS = {
    "bright": {"background": 45.0, "pile": 205.0, "plate": 120.0, "below": 80.0},
    "dark": {"background": 210.0, "pile": 65.0, "plate": 130.0, "below": 170.0},
}


def subpixel(x: float, y: float) -> tuple[int, int]:
    """A point in pixels (float) as cv2's fixed-point coordinates at :data:`SUBPIXEL_SHIFT` bits."""
    return int(round(x * SUBPIXEL_ONE)), int(round(y * SUBPIXEL_ONE))


def render_silhouette(particles, mm_per_px: float = 0.125, view: str | float = "front",
                      image_size: tuple[int, int] | None = None, *, polarity: str = "dark",
                      plate_thickness_mm: float = 3.0, margin_mm: float = 10.0,
                      blur_sigma: float = 0.6, seed: int = 0, return_plate_row: bool = False):
    """Draw a simulated pile as a front photo: each sphere a filled disc on a plate.

    The camera is orthographic; ``view="front"`` looks along +y (image right = +x),
    ``"side"`` along -x (image right = +y), a number is the azimuth in degrees with the
    horizontal image axis u = x cos(a) + y sin(a), as in
    :func:`ricecal.measure.profile.profile_from_particles`. The plate surface z = 0 is a horizontal
    line with the plate edge (``plate_thickness_mm``) and a table below it, so
    :func:`ricecal.measure.photo.measure_photo` measures the picture like a photo.

    Parameters
    ----------
    particles : ricecal.model.particles.Particles
        Spheres, SI metres, plate at z = 0.
    mm_per_px : float
        Scale, mm per pixel.
    view : {"front", "side"} or float
        Viewing direction (see above).
    image_size : (int, int), optional
        (width, height) in px, with the plate surface at 80 % of the height. By default
        the pile plus ``margin_mm`` on each side, the plate edge and ``margin_mm`` below
        it. The axis u = 0 is the centre column.
    polarity : {"dark", "bright"}
        Dark grains on a bright backdrop or the reverse.
    plate_thickness_mm, margin_mm : float
        Visible plate edge thickness and margins, mm.
    blur_sigma : float
        Gaussian blur of the drawn image, px (0 for none).
    seed : int
        Seed of the per-grain shade variation.
    return_plate_row : bool
        Also return the image row of the plate surface (px from the top), the camera
        calibration a recording may give as ``camera.plate_row_px``.

    Returns
    -------
    numpy.ndarray or (numpy.ndarray, float)
        (height, width) uint8 grey image, and the plate row if asked.
    """
    if polarity not in LEVELS:
        raise ValueError(f"polarity must be 'bright' or 'dark', not {polarity!r}")
    az = {"front": 0.0, "side": 90.0}.get(view, view) if isinstance(view, str) else float(view)
    if isinstance(az, str):
        raise ValueError(f"view must be 'front', 'side' or an azimuth in degrees, not {view!r}")
    pos = np.asarray(particles.positions_m, float) * 1e3
    rad = np.asarray(particles.radii_m, float) * 1e3
    a = math.radians(az)
    u = pos[:, 0] * math.cos(a) + pos[:, 1] * math.sin(a)
    z = pos[:, 2]
    keep = z + rad > 0
    u, z, rad = u[keep], z[keep], rad[keep]
    lv = LEVELS[polarity]
    if image_size is None:
        umax = float(np.max(np.abs(u) + rad)) if u.size else 10.0
        zmax = float(np.max(z + rad)) if u.size else 10.0
        width = int(math.ceil(2 * (umax + margin_mm) / mm_per_px)) + 1
        plate_y = (zmax + margin_mm) / mm_per_px
        height = int(math.ceil(plate_y + (plate_thickness_mm + margin_mm) / mm_per_px))
    else:
        width, height = (int(v) for v in image_size)
        plate_y = 0.8 * height
    cx = 0.5 * (width - 1)
    img = np.full((height, width), lv["background"], np.float32)
    rng = np.random.default_rng(seed)
    shade = lv["pile"] + rng.normal(0.0, 6.0, u.size)
    for ui, zi, ri, si in zip(cx + u / mm_per_px, plate_y - z / mm_per_px, rad / mm_per_px, shade):
        cv2.circle(img, subpixel(ui, zi), max(1, int(round(ri * SUBPIXEL_ONE))), float(si), -1, cv2.LINE_AA, SUBPIXEL_SHIFT)
    t_px = plate_thickness_mm / mm_per_px
    for y0, y1, level in ((plate_y, plate_y + t_px, lv["plate"]), (plate_y + t_px, height + 5, lv["below"])):
        quad = np.array([subpixel(-5, y0), subpixel(width + 5, y0), subpixel(width + 5, y1), subpixel(-5, y1)], np.int32)
        cv2.fillPoly(img, [quad], level, cv2.LINE_AA, SUBPIXEL_SHIFT)
    if blur_sigma:
        img = cv2.GaussianBlur(img, (0, 0), blur_sigma)
    log.debug("rendered %d spheres into %dx%d px, plate row %.1f", u.size, width, height, plate_y)
    out = np.clip(np.round(img), 0, 255).astype(np.uint8)
    return (out, float(plate_y)) if return_plate_row else out
