"""Angle of repose from a front photograph of a pile (the paper's "AOR test").

The paper photographs the still pile from the front, binarises the image, extracts the
boundary and fits straight lines to both flanks; AOR = atan(slope). Here:

1. **Grey, denoise**: median filter (noise, JPEG ringing), then a small Gaussian.
2. **Flatten the lighting**: the backdrop is exp(polynomial of degree <= 3 in x, y),
   fitted to the log of a thumbnail by Tukey-weighted least squares started from the
   image border with a shrinking outlier cut (pile, plate, clutter drop out); dividing
   by it makes the backdrop 1 under any gradient or vignetting.
3. **Threshold, polarity**: Otsu on the flattened image over the backdrop and one side
   only (darker or brighter), so a third grey (plate edge, table) cannot pull it off.
   ``polarity="auto"`` tries both; the larger valid pile wins.
4. **Level**: the plate edge is the long near-horizontal line of the scene: Hough on
   horizontal Canny edges (+-15 deg), refined by least squares on its edge pixels; the
   image is rotated to make it horizontal (camera roll). Without a line the flat base
   of the pile gives the angle.
5. **Pile, plate line**: after opening, closing and hole filling, the pile is the
   largest region that stands on the plate line and narrows upward. The plate line is
   the flat bottom of that region, or the top of the band it merges with (plate edge
   in the foreground), or the given ``plate_row_px``.
6. **Boundary**: the upper envelope per column, placed to sub-pixel where the profile
   crosses half-way between the local backdrop and the local pile (immune to residual
   shading and blur), gives a :class:`~ricecal.measure.pile.PileProfile` in mm (px without a
   scale: the angle is scale-free), x = 0 on the axis (mid-point of the flanks).
7. **Fit**: :func:`ricecal.measure.profile.fit_flanks`, the same fit as for simulated piles.

:func:`render_silhouette` draws simulated particles as such a photo, so dumps can go
through :func:`measure_photo` too; :func:`annotate` draws the result on the photo.
"""

from __future__ import annotations

import logging
import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ricecal.errors import InputError
from ricecal.measure.pile import PileProfile
from ricecal.measure.profile import AORResult, fit_flanks
from ricecal.measure.render import render_silhouette  # noqa: F401  (re-exported: the photo path's renderer)

__all__ = ["PhotoMeasurement", "annotate", "measure_photo", "render_silhouette"]

log = logging.getLogger(__name__)

#: Minimum pile height, px, and as a fraction of the image height.
MIN_PILE_PX, MIN_PILE_FRAC = 8, 0.03
#: Minimum contrast of the pile against the backdrop, in backdrop noise standard deviations,
#: and as a fraction of the backdrop brightness.
MIN_CONTRAST, MIN_REL_CONTRAST = 4.0, 0.1
#: Minimum grey range (0-255 scale, 0.5-99.5 percentile) of a usable image.
MIN_RANGE = 6.0
_THUMB = 160
_HOUGH_HALF_RANGE_DEG = 15.0


@dataclass(frozen=True, eq=False)
class PhotoMeasurement:
    """Result of :func:`measure_photo`.

    Parameters
    ----------
    profile : PileProfile
        Upper boundary h(x) of the pile, mm (px if ``mm_per_px`` is None).
    aor : ricecal.measure.profile.AORResult
        Flank fits.
    threshold : float
        Threshold on the flattened image (backdrop = 1), dimensionless.
    polarity : str
        ``"dark"`` (pile darker than the backdrop) or ``"bright"``.
    plate_row_px : float
        Plate surface row in the levelled image (the photo rotated by ``plate_tilt_deg``
        about its centre), pixel-centre coordinates.
    plate_tilt_deg : float
        Angle by which the plate line descends to the right in the original image, deg.
    plate_source : str
        ``"given"``, ``"pile-base"`` (flat bottom of the pile region), ``"plate-band"`` (top of
        the plate edge in the foreground) or ``"under-grains"`` (bottom of a layer of grains
        lying one deep on the plate around the pile).
    mm_per_px : float or None
        Scale used, mm/px.
    axis_col_px : float
        Pile axis column in the levelled image, px.
    boundary_px : numpy.ndarray
        (N, 2) upper boundary points (column, row) in the original image, px.
    mask : numpy.ndarray
        Boolean pile mask in the levelled image.
    rotation : numpy.ndarray
        2x3 affine transform from photo to levelled image (of the roi) coordinates.
    contrast : float
        |pile - backdrop| / backdrop noise, dimensionless.
    source : str
        File name or ``"<array>"``.
    image_shape : tuple
        (rows, columns) of the whole photo.
    """

    profile: PileProfile
    aor: AORResult
    threshold: float
    polarity: str
    plate_row_px: float
    plate_tilt_deg: float
    plate_source: str
    mm_per_px: float | None
    axis_col_px: float
    boundary_px: np.ndarray
    mask: np.ndarray
    rotation: np.ndarray
    contrast: float
    source: str
    image_shape: tuple

    def to_dict(self) -> dict:
        """Plain-type summary (no arrays) for JSON/CSV."""
        return {**self.aor.to_dict(), "file": self.source, "units": "mm" if self.mm_per_px else "px",
                "mm_per_px": self.mm_per_px, "threshold": float(self.threshold),
                "polarity": self.polarity, "plate_row_px": float(self.plate_row_px),
                "plate_tilt_deg": float(self.plate_tilt_deg), "plate_source": self.plate_source,
                "axis_col_px": float(self.axis_col_px), "contrast": float(self.contrast),
                "image_rows": int(self.image_shape[0]), "image_cols": int(self.image_shape[1])}


# --------------------------------------------------------------------------- loading
def _load_grey(image) -> tuple[np.ndarray, str]:
    """Image file or array → float32 grey on the 0-255 scale, and a name for messages."""
    if isinstance(image, (str, Path)):
        name = str(image)
        if not Path(name).is_file():
            raise InputError(f"{name}: photo not found")
        arr = cv2.imread(name, cv2.IMREAD_UNCHANGED)
        if arr is None or arr.size == 0:
            raise InputError(f"{name}: cannot read image (not an image format OpenCV can decode)")
    else:
        name, arr = "<array>", np.asarray(image)
        if arr.ndim not in (2, 3) or arr.size == 0:
            raise InputError(f"{name}: expected a 2-D grey or 3-D colour image, got shape {arr.shape}")
    g = arr.astype(np.float32)
    if g.ndim == 3:
        g = g[:, :, 0] if g.shape[2] == 1 else cv2.cvtColor(np.ascontiguousarray(g[:, :, :3]),
                                                            cv2.COLOR_BGR2GRAY)
    if arr.dtype != np.uint8:  # 16-bit (maybe 12-bit data) or float: stretch to 0-255
        if not np.isfinite(g).all():
            raise InputError(f"{name}: image has non-finite pixels")
        top = float(g.max())
        if (arr.dtype == np.uint16 or top > 255.0) and top > 0:
            g *= 255.0 / top
        elif 0.0 < top <= 1.0:
            g *= 255.0
    return g, name


def _denoise(g: np.ndarray, k: int) -> np.ndarray:
    g8 = np.clip(np.round(g), 0, 255).astype(np.uint8)
    d = cv2.medianBlur(g8, k).astype(np.float32)
    return cv2.GaussianBlur(d, (0, 0), 0.8)


# ------------------------------------------------------------------------- flattening
def _design(xn: np.ndarray, yn: np.ndarray, deg: int) -> np.ndarray:
    cols = [xn ** i * yn ** j for i in range(deg + 1) for j in range(deg + 1 - i)]
    return np.stack(cols, axis=-1)


def _wls(a: np.ndarray, y: np.ndarray, wgt: np.ndarray) -> np.ndarray:
    """Weighted least squares by the (small) normal equations."""
    aw = a * wgt[:, None]
    return np.linalg.lstsq(aw.T @ a, aw.T @ y, rcond=None)[0]


def _flatten(g: np.ndarray) -> tuple[np.ndarray, float]:
    """Divide out the backdrop illumination; returns (flat image, backdrop noise sigma).

    The backdrop is log I = polynomial(x, y), fitted with Tukey weights on a thumbnail;
    sigma is the robust standard deviation of the backdrop in the flattened image.
    """
    h, w = g.shape
    s = _THUMB / max(h, w)
    small = cv2.resize(g, (max(8, int(w * s)), max(8, int(h * s))), interpolation=cv2.INTER_AREA)
    sh, sw = small.shape
    ly = np.log(np.maximum(small, 1.0)).ravel()
    yy, xx = np.mgrid[0:sh, 0:sw]
    xn, yn = (2.0 * xx / (sw - 1) - 1.0).ravel(), (2.0 * yy / (sh - 1) - 1.0).ravel()
    border = np.zeros((sh, sw), bool)
    border[:2, :] = True
    border[: int(0.6 * sh), :2] = True
    border[: int(0.6 * sh), -2:] = True
    border = border.ravel()
    a1 = _design(xn, yn, 1)
    coef = _wls(a1[border], ly[border], np.ones(int(border.sum())))
    model = a1 @ coef
    for deg, cut in ((1, 0.7), (2, 0.45), (2, 0.3), (3, 0.2), (3, 0.14), (3, 0.1), (3, 0.1)):
        r = ly - model
        inl = np.abs(r) < cut
        sig = 1.4826 * np.median(np.abs(r[inl] - np.median(r[inl]))) if inl.sum() > 20 else cut
        c = max(cut, 5.0 * sig)
        wgt = np.clip(1.0 - (r / c) ** 2, 0.0, None) ** 2
        if wgt.sum() < 10:
            break
        a = _design(xn, yn, deg)
        coef = _wls(a, ly, wgt)
        model = a @ coef
    # the smooth model, resized with the same pixel-centre convention as INTER_AREA
    bg = cv2.resize(model.reshape(sh, sw).astype(np.float32), (w, h), interpolation=cv2.INTER_LINEAR)
    flat = g / np.exp(bg)
    r = ly - model
    inl = np.abs(r) < 0.1
    sigma = 1.4826 * float(np.median(np.abs(r[inl] - np.median(r[inl])))) if inl.any() else 0.05
    return flat.astype(np.float32), max(sigma, 1e-3)


def _otsu(v: np.ndarray) -> float:
    """Otsu's threshold of the values ``v`` (256-bin histogram)."""
    lo, hi = float(np.min(v)), float(np.max(v))
    if hi <= lo:
        return lo
    hist, edges = np.histogram(v, bins=256, range=(lo, hi))
    p = hist.astype(float) / hist.sum()
    centres = 0.5 * (edges[:-1] + edges[1:])
    w0 = np.cumsum(p)
    m0 = np.cumsum(p * centres)
    mt = m0[-1]
    with np.errstate(divide="ignore", invalid="ignore"):
        between = (mt * w0 - m0) ** 2 / (w0 * (1.0 - w0))
    between[~np.isfinite(between)] = 0.0
    return float(edges[int(np.argmax(between)) + 1])


def _threshold(flat: np.ndarray, polarity: str, sigma: float) -> tuple[float, float, float]:
    """Otsu threshold for one polarity over backdrop + that side.

    Returns (threshold, |median foreground - 1| relative to the backdrop, the same in
    backdrop noise standard deviations).
    """
    v = flat[::2, ::2].ravel()
    if polarity == "dark":
        v = v[v < 1.0 + 3.0 * sigma]
    else:
        v = v[v > 1.0 - 3.0 * sigma]
    if v.size < 16:
        return 1.0, 0.0, 0.0
    t = _otsu(v)
    fg = v[v < t] if polarity == "dark" else v[v > t]
    diff = abs(float(np.median(fg)) - 1.0) if fg.size else 0.0
    return t, diff, diff / sigma


# ----------------------------------------------------------------------------- tilt
def _horizontal_edges(den: np.ndarray) -> np.ndarray:
    """Canny edges whose gradient is within 15 degrees of vertical (horizontal edges)."""
    g8 = np.clip(np.round(den), 0, 255).astype(np.uint8)
    gx = cv2.Sobel(g8, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(g8, cv2.CV_32F, 0, 1, ksize=3)
    mag = np.hypot(gx, gy)
    hi = max(float(np.percentile(mag, 97)), 20.0)
    edges = cv2.Canny(g8, 0.4 * hi, hi, L2gradient=True) > 0
    return edges & (np.abs(gy) > np.abs(gx) * math.tan(math.radians(90 - _HOUGH_HALF_RANGE_DEG)))


def _tilt_from_lines(hedges: np.ndarray) -> float | None:
    """Tilt (deg, plate descending to the right) of the strongest horizontal line, or None."""
    h, w = hedges.shape
    e8 = hedges.astype(np.uint8) * 255
    half = math.radians(_HOUGH_HALF_RANGE_DEG)
    lines = cv2.HoughLines(e8, 1, math.pi / 1800, max(30, int(0.2 * w)),
                           min_theta=math.pi / 2 - half, max_theta=math.pi / 2 + half)
    if lines is None or len(lines) == 0:
        return None
    rho, theta = (float(v) for v in lines[0][0])
    ys, xs = np.nonzero(hedges)
    d = np.abs(xs * math.cos(theta) + ys * math.sin(theta) - rho)
    slope = 0.0
    for tol in (2.5, 1.5):
        sel = d < tol
        if sel.sum() < 20:
            return None
        slope, icpt = np.polyfit(xs[sel], ys[sel], 1)
        d = np.abs(ys - (slope * xs + icpt)) / math.hypot(1.0, slope)
    return math.degrees(math.atan(slope))


# ----------------------------------------------------------------------------- pile
def _fg(flat: np.ndarray, t: float, polarity: str) -> np.ndarray:
    return flat < t if polarity == "dark" else flat > t


def _clean(mask: np.ndarray, k: int) -> np.ndarray:
    ker = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))
    m = cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_OPEN, ker)
    m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, ker)
    # fill holes: background components that do not touch the image border
    inv = (1 - m).astype(np.uint8)
    n, lab = cv2.connectedComponents(inv, connectivity=4)
    edge = np.unique(np.concatenate([lab[0], lab[-1], lab[:, 0], lab[:, -1]]))
    holes = ~np.isin(lab, edge) & (inv > 0)
    return (m > 0) | holes


#: A band under the heap no thicker than this share of the heap's height is taken for grains
#: lying one deep on the plate when the grain size is not known.
LAYER_SHARE = 0.12
#: ... and, when it is, no thicker than this many grain thicknesses.
LAYER_GRAINS = 1.6
#: :func:`_grain_layer`'s answer for a "band" that is neither a plate edge nor a layer of grains.
NOT_A_BAND = (math.nan, "")


def _grain_layer(comp: np.ndarray, r_top: int, layer_px: float | None) -> tuple[float, str] | None:
    """The plate row under a band whose top is row ``r_top``, if grains lie on the plate there.

    A plate edge in the foreground spans the frame. Grains lying one deep around a heap end
    inside it, and the band they make is about one grain thick: measured in the columns
    where the region holds nothing above the band (the layer alone), its median thickness is
    at most ``layer_px`` (or :data:`LAYER_SHARE` of the heap's height). The plate is then the
    band's bottom, where the grains rest: ``"under-grains"``. When the region below ``r_top``
    spans the frame (the plate edge, with grains lying on it nearer the heap) and its top in the
    outer tenth of the frame on both sides lies lower than ``r_top``, the plate is that lower
    top: ``"plate-band"``.
    Returns None when the band's top is the plate, and :data:`NOT_A_BAND` when the band ends
    inside the frame and is thicker than a grain (a flat heap's widening foot, not a band).
    """
    h, w = comp.shape
    rows = np.flatnonzero(comp.any(axis=1))
    cols = np.flatnonzero(comp[r_top:r_top + 3].any(axis=0))
    if cols.size < 4:
        return None
    top = comp.argmax(axis=0)
    below = np.flatnonzero(comp[r_top:].any(axis=0))
    if below[0] <= 2 and below[-1] >= w - 3:  # the region reaches the frame's edges: a plate edge
        edge = max(4, int(0.1 * w))
        outer = [below[below < edge], below[below > w - 1 - edge]]
        lows = [float(np.median(top[c])) for c in outer]
        if min(lows) > r_top + 2 and abs(lows[0] - lows[1]) <= 2:  # grains lie on it nearer the heap
            return float(np.mean(lows)) - 0.5, "plate-band"
        return None
    alone = cols[top[cols] >= r_top - 1]  # nothing of the heap above the band here
    if alone.size < 4:
        return NOT_A_BAND
    bottom = h - 1 - comp[::-1, alone].argmax(axis=0)
    thick = bottom - top[alone] + 1
    limit = layer_px if layer_px else LAYER_SHARE * (r_top - rows[0])
    if np.median(thick) > limit:  # neither a plate edge nor one grain: the heap's own widening foot
        return NOT_A_BAND
    return float(np.median(bottom)) + 0.5, "under-grains"


def _plate_from_component(comp: np.ndarray, layer_px: float | None = None) -> tuple[float, str]:
    """Plate surface row (continuous) under a candidate region, and how it was found.

    Going down from the top, the region's fill fraction per row grows slowly along a
    heap; a jump of more than 0.12 of its column span within two rows is the top of a
    band that the heap stands on. A band that spans the frame is the plate edge in the
    foreground: the plate is its top, ``"plate-band"``. A thin band that ends inside the
    frame is grains lying one deep on the plate around the heap (:func:`_grain_layer`): the
    plate is its bottom, ``"under-grains"``; a thicker one is the foot of a flat heap. Otherwise
    the plate is the flat bottom of the region: ``"pile-base"``.
    """
    rows = np.flatnonzero(comp.any(axis=1))
    cols = np.flatnonzero(comp.any(axis=0))
    sub = comp[rows[0]:rows[-1] + 1, cols[0]:cols[-1] + 1]
    frac = sub.sum(axis=1) / float(sub.shape[1])
    if frac.size > 6:
        jump = frac[2:] - frac[:-2]
        cand = np.flatnonzero((jump > 0.12) & (frac[2:] > 0.6))
        if cand.size:
            i = int(cand[0])
            j = min(i + int(np.argmax(jump[i:i + 3])), frac.size - 3)  # steepest rise nearby
            r = j + 1 + (1 if frac[j + 2] - frac[j + 1] > frac[j + 1] - frac[j] else 0)
            under = _grain_layer(comp, int(rows[0] + r), layer_px)
            if under is None:
                return float(rows[0] + r) - 0.5, "plate-band"
            if under is not NOT_A_BAND:
                return under
    bottom = sub.shape[0] - 1 - sub[::-1].argmax(axis=0)
    span = bottom.size
    mid = slice(int(0.2 * span), max(int(0.8 * span), int(0.2 * span) + 1))
    return float(rows[0] + np.median(bottom[mid])) + 0.5, "pile-base"


def _pile_on_plate(comp: np.ndarray, plate_y: float, min_h: float,
                   flat_base: bool = False) -> np.ndarray | None:
    """The heap-shaped part of ``comp`` above ``plate_y`` touching it, or None.

    A heap is at least ``min_h`` px high and narrows upward: its width at 20 % of the
    height exceeds 1.2 times that at 80 % (centrally symmetric shapes - discs,
    rectangles, lines - fail). With ``flat_base`` its bottom edge must also be a
    straight horizontal line (interquartile range <= max(3 px, 8 % of the height)).
    """
    r_end = int(math.floor(plate_y + 0.5))  # first row at or below the plate surface
    if r_end < 2:
        return None
    above = comp.copy()
    above[r_end:] = False
    n, lab, stats, _ = cv2.connectedComponentsWithStats(above.astype(np.uint8), connectivity=8)
    best, best_area = None, 0
    for i in range(1, n):
        y, hh, area = stats[i, cv2.CC_STAT_TOP], stats[i, cv2.CC_STAT_HEIGHT], stats[i, cv2.CC_STAT_AREA]
        if y + hh < r_end - 3 or area <= best_area:
            continue  # floats above the plate
        best, best_area = i, area
    if best is None:
        return None
    pile = lab == best
    rows = np.flatnonzero(pile.any(axis=1))
    height = plate_y - (rows[0] - 0.5)
    if height < min_h:
        return None
    w = []
    for f in (0.2, 0.5, 0.8):
        c = np.flatnonzero(pile[int(np.clip(round(plate_y - f * height), rows[0], rows[-1]))])
        w.append(c[-1] - c[0] + 1 if c.size else 0)
    if not (w[0] > 1.2 * w[2] and w[0] >= 0.5 * height and w[1] > 0):
        return None
    if flat_base and not _flat_bottom(pile, min_h):
        return None
    return pile


def _flat_bottom(region: np.ndarray, min_h: float) -> bool:
    """True if the bottom edge of the central 60 % of ``region`` is a horizontal line.

    Interquartile range of the bottom rows <= max(3 px, 8 % of the region's height).
    """
    rows = np.flatnonzero(region.any(axis=1))
    cols = np.flatnonzero(region.any(axis=0))
    cols = cols[int(0.2 * cols.size): max(int(0.8 * cols.size), int(0.2 * cols.size) + 1)]
    bottom = region.shape[0] - 1 - region[::-1, cols].argmax(axis=0)
    q1, q3 = np.percentile(bottom, [25, 75])
    return bool(q3 - q1 <= max(3.0, 0.08 * max(rows[-1] - rows[0] + 1, min_h)))


def _find_pile(mask: np.ndarray, plate_y: float | None, min_h: float, strict: bool = True,
               layer_px: float | None = None):
    """Largest heap standing on the plate line: (pile mask, plate row, source) or None."""
    n, lab, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    order = np.argsort(-stats[1:, cv2.CC_STAT_AREA])[:6] + 1
    for i in order:
        if stats[i, cv2.CC_STAT_AREA] < 4 * min_h:
            break
        comp = lab == i
        py, how = (plate_y, "given") if plate_y is not None else _plate_from_component(comp, layer_px)
        if strict and how == "pile-base" and not _flat_bottom(comp, min_h):
            continue
        pile = _pile_on_plate(comp, py, min_h, flat_base=strict and how == "pile-base")
        if pile is not None:
            return pile, py, how
    return None


def _envelope(pile: np.ndarray, flat: np.ndarray, t: float, polarity: str, reach: int):
    """Sub-pixel top edge row per column of ``pile`` (NaN where empty).

    The edge is where the column's profile crosses half-way between the local backdrop
    (median of ``reach`` .. 3 ``reach`` px above the binary edge) and the local pile
    (the same below, pile pixels only), interpolated linearly; so residual shading and
    blur do not move it. Where that fails the global threshold ``t`` is used.
    """
    h = pile.shape[0]
    score = flat if polarity == "bright" else -flat
    tt = t if polarity == "bright" else -t
    cols = np.flatnonzero(pile.any(axis=0))
    y0 = pile[:, cols].argmax(axis=0)
    top = np.full(pile.shape[1], np.nan)
    offs = np.arange(-3 * reach, 3 * reach + 1)
    rows = y0[:, None] + offs[None, :]
    inside = (rows >= 0) & (rows < h)
    rc = np.clip(rows, 0, h - 1)
    win = score[rc, cols[:, None]].astype(float)
    in_pile = pile[rc, cols[:, None]]
    above = np.where(inside[:, : 2 * reach + 1] & ~in_pile[:, : 2 * reach + 1], win[:, : 2 * reach + 1], np.nan)
    below = np.where(inside[:, -2 * reach - 1:] & in_pile[:, -2 * reach - 1:], win[:, -2 * reach - 1:], np.nan)
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN windows
        lo, hi = np.nanmedian(above, axis=1), np.nanmedian(below, axis=1)
    bg = 1.0 if polarity == "bright" else -1.0
    ok = np.isfinite(lo) & np.isfinite(hi) & (hi - lo > 0.5 * abs(tt - bg))
    level = np.where(ok, 0.5 * (lo + hi), tt)
    # first crossing of the level going down through the central +-reach rows
    c0 = 2 * reach
    seg = win[:, c0: c0 + 2 * reach + 1]
    hit = seg >= level[:, None]
    j = np.where(hit.any(axis=1), hit.argmax(axis=1), reach)
    f1 = seg[np.arange(seg.shape[0]), j]
    f0 = win[np.arange(seg.shape[0]), c0 + j - 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.where(f1 > f0, (f1 - level) / (f1 - f0), 0.5)
    top[cols] = y0 + (j - reach) - np.clip(frac, 0.0, 1.0)
    return top


# --------------------------------------------------------------------------- public
def measure_photo(image, mm_per_px: float | None = None, plate_row_px: float | None = None, *,
                  plate_tilt_deg: float | None = None, polarity: str = "auto",
                  threshold: float | None = None, window: tuple[float, float] | None = None,
                  denoise_px: int | None = None,
                  roi: tuple[int, int, int, int] | None = None,
                  grain_thickness_mm: float | None = None) -> PhotoMeasurement:
    """Measure the angle of repose of a pile on a front photograph.

    Parameters
    ----------
    image : str, pathlib.Path or numpy.ndarray
        Image file (anything OpenCV reads) or array (grey or BGR; uint8, uint16 or float).
    mm_per_px : float, optional
        Scale, mm per pixel. Without it the profile is in px (the angle is scale-free).
    plate_row_px : float, optional
        Row of the plate surface at the image's centre column, px; detected if None.
    plate_tilt_deg : float, optional
        Angle by which the plate line descends to the right, degrees; detected if None.
    polarity : {"auto", "dark", "bright"}
        Pile darker or brighter than the backdrop; ``"auto"`` decides.
    threshold : float, optional
        Threshold on the flattened image (backdrop = 1) instead of Otsu's; with
        ``polarity="auto"`` a value below 1 means a dark pile, above 1 a bright one.
    window : (float, float), optional
        Height window passed to :func:`ricecal.measure.profile.fit_flanks` (its default if None).
    denoise_px : int, optional
        Median filter size, px (odd); default scales with the image (3 px per 600 px).
    roi : (int, int, int, int), optional
        Region (x0, y0, x1, y1) of the photo to measure, px, e.g. to leave out the funnel
        or a ruler. ``plate_row_px`` (a whole-photo row, at the roi's centre column),
        ``boundary_px`` and ``rotation`` refer to the whole photo; the levelled
        quantities (``plate_row_px``, ``axis_col_px``, ``mask`` of the result) to the roi.
    grain_thickness_mm : float, optional
        Grain thickness, mm (a recording's ``grain``). With ``mm_per_px`` it tells a band of
        grains lying one deep on the plate (at most :data:`LAYER_GRAINS` thicknesses) from a
        plate edge; without it the band may be at most :data:`LAYER_SHARE` of the pile height.

    Returns
    -------
    PhotoMeasurement

    Raises
    ------
    InputError
        Unreadable file, uniform image (no contrast), or no pile standing on a plate line.
    """
    if polarity not in ("auto", "dark", "bright"):
        raise ValueError(f"polarity must be 'auto', 'dark' or 'bright', not {polarity!r}")
    g, name = _load_grey(image)
    shape, x0, y0 = g.shape, 0, 0
    if roi is not None:
        x0, y0, x1, y1 = (int(v) for v in roi)
        if not (0 <= x0 < x1 <= g.shape[1] and 0 <= y0 < y1 <= g.shape[0]):
            raise InputError(f"{name}: roi {tuple(roi)} is not inside the {g.shape[1]}x{g.shape[0]} image")
        g = g[y0:y1, x0:x1]
        plate_row_px = None if plate_row_px is None else plate_row_px - y0
    h, w = g.shape
    k = denoise_px or max(3, 2 * int(round(min(h, w) / 1200.0)) + 3)
    k = k + 1 - k % 2
    den = _denoise(g, k)
    lo, hi = np.percentile(den[::2, ::2], [0.5, 99.5])
    if hi - lo < MIN_RANGE:
        raise InputError(f"{name}: no contrast (grey range {hi - lo:.1f} of 255); "
                         "check exposure and that the pile is in view")
    flat, sigma = _flatten(den)
    # level the horizon
    if plate_tilt_deg is None:
        tilt = _tilt_from_lines(_horizontal_edges(den))
        tilt_src = "line" if tilt is not None else None
    else:
        tilt, tilt_src = float(plate_tilt_deg), "given"
    min_h = max(MIN_PILE_PX, MIN_PILE_FRAC * h)
    layer_px = (LAYER_GRAINS * grain_thickness_mm / mm_per_px) if (grain_thickness_mm and mm_per_px) else None
    if polarity == "auto" and threshold is not None:
        polarity = "dark" if threshold < 1.0 else "bright"
    cands = ("dark", "bright") if polarity == "auto" else (polarity,)
    best, contrasts = None, {}
    for pol in cands:
        t, rel, con = _threshold(flat, pol, sigma)
        if threshold is not None:
            t = float(threshold)
        elif rel < MIN_REL_CONTRAST or con < MIN_CONTRAST:
            contrasts[pol] = (rel, con)
            continue
        res = _measure_levelled(flat, t, pol, tilt or 0.0, plate_row_px, min_h, k,
                                strict=tilt is not None, layer_px=layer_px)
        if res is not None and tilt is None:  # no plate line seen: level on the pile base
            base_tilt = _base_tilt(res[0]) if res[4] == "pile-base" else 0.0
            res = _measure_levelled(flat, t, pol, base_tilt, plate_row_px, min_h, k, strict=True, layer_px=layer_px)
        if res is None:
            continue
        if best is None or res[0].sum() > best[1][0].sum():
            best = (pol, res, t, con)
    if best is None:
        if len(contrasts) == len(cands):
            rel, con = max(contrasts.values())
            raise InputError(f"{name}: no contrast between pile and backdrop (best {100 * rel:.0f} % "
                             f"of the backdrop, {con:.1f} noise sd; need {100 * MIN_REL_CONTRAST:.0f} "
                             f"% and {MIN_CONTRAST:g})")
        raise InputError(f"{name}: no pile found standing on a plate line; check the framing "
                         "or give plate_row_px")
    pol, (pile, flat_l, m, plate_y, how, tilt_used), t, con = best
    top = _envelope(pile, flat_l, t, pol, max(3, int(round(min(h, w) / 150))))
    hpx = plate_y - top
    hpx[hpx <= 0] = np.nan
    # axis: mid-point between the flanks at 30-70 % of the height
    rows = np.flatnonzero(pile.any(axis=1))
    height = plate_y - (rows[0] - 0.5)
    mids = []
    for r in range(int(plate_y - 0.7 * height), int(plate_y - 0.3 * height) + 1):
        c = np.flatnonzero(pile[r])
        if c.size:
            mids.append(0.5 * (c[0] + c[-1]))
    axis = float(np.mean(mids)) if mids else float(np.nanmean(np.flatnonzero(pile.any(axis=0))))
    scale = float(mm_per_px) if mm_per_px else 1.0
    cols = np.arange(w, dtype=float)
    profile = PileProfile(x_mm=(cols - axis) * scale, h_mm=hpx * scale, source="photo",
                          resolution_mm=scale, axis_x_mm=axis * scale,
                          meta={"file": name, "path": name, "units": "mm" if mm_per_px else "px",
                                "mm_per_px": mm_per_px, "threshold": t, "polarity": pol,
                                "plate_row_px": plate_y, "plate_tilt_deg": tilt_used,
                                "plate_source": how, "tilt_source": tilt_src or "pile-base"})
    aor = fit_flanks(profile) if window is None else fit_flanks(profile, window=window)
    ok = np.isfinite(top)
    m = m @ np.array([[1.0, 0.0, -x0], [0.0, 1.0, -y0], [0.0, 0.0, 1.0]])  # from whole photo
    minv = cv2.invertAffineTransform(m)
    pts = np.stack([cols[ok], top[ok], np.ones(ok.sum())], axis=1) @ minv.T
    log.info("%s: AOR %.2f deg (left %.2f, right %.2f), %s pile, threshold %.3f, plate row %.1f "
             "(%s), tilt %.2f deg", name, aor.aor_deg, aor.aor_left_deg, aor.aor_right_deg,
             pol, t, plate_y, how, tilt_used)
    return PhotoMeasurement(profile=profile, aor=aor, threshold=t, polarity=pol,
                            plate_row_px=plate_y, plate_tilt_deg=tilt_used, plate_source=how,
                            mm_per_px=mm_per_px, axis_col_px=axis, boundary_px=pts,
                            mask=pile, rotation=m, contrast=con, source=name, image_shape=shape)


def _measure_levelled(flat, t, pol, tilt, plate_row_px, min_h, k, strict=True, layer_px=None):
    """Level, binarise, find the pile: (pile, levelled flat, M, plate_y, how, tilt) or None."""
    h, w = flat.shape
    m = cv2.getRotationMatrix2D((0.5 * (w - 1), 0.5 * (h - 1)), tilt, 1.0)
    flat_l = flat if tilt == 0 else cv2.warpAffine(flat, m, (w, h), flags=cv2.INTER_LINEAR,
                                                   borderMode=cv2.BORDER_REPLICATE)
    plate_y = None
    if plate_row_px is not None:
        plate_y = float((m @ np.array([0.5 * (w - 1), float(plate_row_px), 1.0]))[1])
    mask = _clean(_fg(flat_l, t, pol), k)
    found = _find_pile(mask, plate_y, min_h, strict, layer_px)
    if found is None:
        return None
    pile, py, how = found
    return pile, flat_l, m, py, how, tilt


def _base_tilt(pile: np.ndarray) -> float:
    """Tilt from a line fit to the bottom edge of the pile's central 60 %, deg."""
    cols = np.flatnonzero(pile.any(axis=0))
    cols = cols[int(0.2 * cols.size): max(int(0.8 * cols.size), int(0.2 * cols.size) + 2)]
    bottom = pile.shape[0] - 1 - pile[::-1, cols].argmax(axis=0)
    slope = np.polyfit(cols, bottom, 1)[0]
    return math.degrees(math.atan(slope))


def _to_bgr(image) -> np.ndarray:
    if isinstance(image, (str, Path)):
        arr = cv2.imread(str(image), cv2.IMREAD_COLOR)
        if arr is None:
            raise InputError(f"{image}: cannot read image (not an image format OpenCV can decode)")
        return arr
    arr = np.asarray(image)
    if arr.ndim == 3 and arr.shape[2] >= 3 and arr.dtype == np.uint8:
        return np.ascontiguousarray(arr[:, :, :3])
    if arr.ndim == 3:
        arr = arr[:, :, 0]
    if arr.dtype == np.uint16:
        arr = arr / 257.0
    elif arr.dtype != np.uint8 and arr.max() <= 1.0:
        arr = arr * 255.0
    g8 = np.clip(np.round(arr), 0, 255).astype(np.uint8)
    return cv2.cvtColor(g8, cv2.COLOR_GRAY2BGR)


def annotate(measurement: PhotoMeasurement, image, out_path) -> Path:
    """Write a PNG of the photo with the boundary, the flank fits and the numbers drawn.

    Green: extracted boundary; red/blue: left/right fitted lines from the toe to the
    apex height (the fitted window is drawn thicker); yellow: plate line. Text: AOR,
    left/right angles, R^2, polarity, threshold and tilt.

    Parameters
    ----------
    measurement : PhotoMeasurement
        Result of :func:`measure_photo` on ``image``.
    image : str, pathlib.Path or numpy.ndarray
        The photo that was measured.
    out_path : str or pathlib.Path
        Output file (PNG recommended).

    Returns
    -------
    pathlib.Path
        ``out_path``.
    """
    m = measurement
    img = _to_bgr(image)
    h, w = img.shape[:2]
    lw = max(1, int(round(w / 600)))
    inv = cv2.invertAffineTransform(m.rotation)
    scale = m.mm_per_px or 1.0

    def to_img(cols, rows):
        pts = np.stack([cols, rows, np.ones_like(cols)], axis=1) @ inv.T
        return np.round(pts * 16).astype(np.int32).reshape(-1, 1, 2)

    def poly(pts, color, thick):
        cv2.polylines(img, [pts], False, color, thick, cv2.LINE_AA, 4)

    poly(to_img(np.array([0.0, w - 1.0]), np.full(2, m.plate_row_px)), (0, 220, 255), lw)
    b = m.boundary_px
    if b.size:
        poly(np.round(b * 16).astype(np.int32).reshape(-1, 1, 2), (0, 200, 0), lw)
    a = m.aor
    for icpt, slope, color in ((a.intercept_left_mm, a.slope_left, (0, 0, 255)),
                               (a.intercept_right_mm, a.slope_right, (255, 80, 0))):
        if not (np.isfinite(slope) and slope != 0):
            continue
        for (h0, h1), thick in (((0.0, a.pile_height_mm), lw), (a.window_mm, 2 * lw + 1)):
            hh = np.array([h0, h1])
            cols = m.axis_col_px + (hh - icpt) / slope / scale
            poly(to_img(cols, m.plate_row_px - hh / scale), color, thick)
    unit = "mm" if m.mm_per_px else "px"
    lines = [f"AOR {a.aor_deg:.2f} deg  (left {a.aor_left_deg:.2f}, right {a.aor_right_deg:.2f})",
             f"R2 {a.r2_left:.4f} / {a.r2_right:.4f}   height {a.pile_height_mm:.1f} {unit}",
             f"{m.polarity} pile, threshold {m.threshold:.3f}, tilt {m.plate_tilt_deg:.2f} deg"]
    fs, font = max(0.45, w / 1300), cv2.FONT_HERSHEY_SIMPLEX
    step = int(32 * fs)
    box_w = max(cv2.getTextSize(t, font, fs, lw)[0][0] for t in lines) + int(20 * fs)
    box = img[: step * len(lines) + int(12 * fs), : min(box_w, w)]
    box[:] = (0.35 * box).astype(np.uint8)  # darkened panel behind the text
    for i, text in enumerate(lines):
        org = (int(10 * fs), step * (i + 1))
        cv2.putText(img, text, org, font, fs, (255, 255, 255), lw, cv2.LINE_AA)
    out = Path(out_path)
    if not cv2.imwrite(str(out), img):
        raise InputError(f"{out}: cannot write the annotated image (check the folder and suffix)")
    log.info("annotated photo written to %s", out)
    return out
