"""Angle of repose from a simulated pile: particle snapshot -> pile profile -> flank fit.

Follows the paper's AOR test: a front view of the settled pile, its upper boundary,
straight least-squares fits of the left and right flanks, AOR = atan(|slope|) per
flank, reported as the mean of left and right.

* :func:`profile_from_particles` -- orthographic front silhouette h(x) of the spheres
  (what a camera looking along +y sees), stray grains removed.
* :func:`azimuthal_profile` -- height envelope in radial bins averaged over azimuth
  sectors, mirrored onto +-r (all-round view of the same pile).
* :func:`fit_flanks` -- the slope fit, independent of where the profile came from (the
  photo module feeds it profiles from images).

The readers live in :mod:`ricecal.measure.dumpio` and are re-exported here.
"""

from __future__ import annotations

import logging
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from scipy import ndimage

from ricecal.measure.dumpio import read_dump, read_particles, read_vtu
from ricecal.errors import InputError, ResultError
from ricecal.model.particles import Particles
from ricecal.measure.pile import PileProfile

__all__ = [
    "AORResult", "DEFAULT_WINDOW", "DEFAULT_SECTORS", "azimuthal_profile", "default_bin_mm",
    "fit_flanks", "measure_aor", "profile_from_particles", "read_dump", "read_particles",
    "read_vtu",
]

log = logging.getLogger(__name__)

#: Default fit window, as fractions of the pile height: excludes toe and apex.
DEFAULT_WINDOW = (0.2, 0.8)
#: Default number of azimuth sectors for :func:`azimuthal_profile`.
DEFAULT_SECTORS = 16
#: Raster size (pixels) above which stray-grain labelling is done on a coarser grid.
_MAX_RASTER_PIXELS = 40_000_000


# ------------------------------------------------------------------------- helpers

def default_bin_mm(particles: Particles) -> float:
    """Default profile bin width: half the median sphere radius, mm.

    Parameters
    ----------
    particles : Particles
        Snapshot; radii in m.

    Returns
    -------
    float
        Bin width in mm (0.375 mm for 0.75 mm spheres).
    """
    if len(particles) == 0:
        raise ResultError(f"{_name(particles)}: no particles in the snapshot")
    return 0.5 * float(np.median(particles.radii_m)) * 1e3


def _name(particles: Particles) -> str:
    return str(particles.meta.get("path", "particles"))


def _select(particles: Particles, atom_types, z_max_mm) -> tuple[np.ndarray, np.ndarray]:
    """Positions (mm) and radii (mm) of the spheres to analyse."""
    keep = np.ones(len(particles), bool)
    if atom_types is not None:
        if particles.atom_type is None:
            raise InputError(f"{_name(particles)}: atom_types={atom_types!r} given but the "
                             "snapshot has no `type` column")
        keep &= np.isin(particles.atom_type, np.atleast_1d(atom_types))
    pos = particles.positions_m * 1e3
    if z_max_mm is not None:
        keep &= pos[:, 2] <= float(z_max_mm)
    keep &= np.isfinite(pos).all(axis=1) & (particles.radii_m > 0)
    if not keep.any():
        raise ResultError(f"{_name(particles)}: no spheres left to analyse (empty snapshot, "
                          "or every sphere removed by atom_types / z_max_mm)")
    return pos[keep], particles.radii_m[keep] * 1e3


def _check_bin(bin_mm, particles: Particles) -> float:
    b = default_bin_mm(particles) if bin_mm is None else float(bin_mm)
    if not (b > 0 and math.isfinite(b)):
        raise InputError(f"bin_mm must be a positive number of mm, got {bin_mm!r}")
    return b


def _wmedian(values: np.ndarray, weights: np.ndarray) -> float:
    order = np.argsort(values)
    cw = np.cumsum(weights[order])
    return float(values[order][np.searchsorted(cw, 0.5 * cw[-1])])


def _silhouette_keep(u: np.ndarray, z: np.ndarray, r: np.ndarray, pix: float,
                     anchor: float | None = None) -> np.ndarray:
    """Mask of the spheres forming the pile in the (u, z) projection.

    Rule: (1) the projected spans [u - r, u + r] are merged into runs separated by gaps
    of at least one pixel; the run containing ``anchor`` (default: the volume-weighted
    median u) is kept -- this drops grains bounced away on the plate. (2) Within that
    run the discs are rasterised (pixel ``pix``, at least a quarter of the median
    radius) and 8-connected blobs labelled, as in
    a binarised photo; the blob holding the most sphere volume is kept -- this drops
    grains in the air (still falling, stuck in the funnel, bouncing) that are not
    touching the pile's silhouette.
    """
    vol = r ** 3
    lo, hi = u - r, u + r
    order = np.argsort(lo, kind="stable")
    cmax = np.maximum.accumulate(hi[order])
    breaks = np.r_[False, lo[order][1:] > cmax[:-1] + pix]
    group = np.empty(u.size, int)
    group[order] = np.cumsum(breaks)
    a = _wmedian(u, vol) if anchor is None else float(anchor)
    inside = np.flatnonzero((lo <= a) & (hi >= a))
    if inside.size:
        g = np.bincount(group[inside], weights=vol[inside]).argmax()
    else:
        g = np.bincount(group, weights=vol).argmax()
    idx = np.flatnonzero(group == g)

    uu, zz, rr = u[idx], z[idx], r[idx]
    u0, z0 = float((uu - rr).min()), float((zz - rr).min())
    span_u, span_z = float((uu + rr).max()) - u0, float((zz + rr).max()) - z0
    p = max(pix, 0.25 * float(np.median(rr)))  # labelling needs no finer pixels
    if (span_u / p + 2) * (span_z / p + 2) > _MAX_RASTER_PIXELS:
        p = math.sqrt(span_u * span_z / _MAX_RASTER_PIXELS) * 1.01
    nu, nz = int(span_u / p) + 2, int(span_z / p) + 2
    grid = np.zeros((nz, nu), bool)
    ci = np.minimum(((uu - u0) / p).astype(int), nu - 1)
    cj = np.minimum(((zz - z0) / p).astype(int), nz - 1)
    grid[cj, ci] = True
    k = int(math.ceil(rr.max() / p)) + 1
    for di in range(-k, k + 1):
        ii = ci + di
        pu = u0 + (ii + 0.5) * p - uu
        for dj in range(-k, k + 1):
            jj = cj + dj
            pz = z0 + (jj + 0.5) * p - zz
            m = (pu * pu + pz * pz <= rr * rr) & (ii >= 0) & (ii < nu) & (jj >= 0) & (jj < nz)
            grid[jj[m], ii[m]] = True
    labels, _ = ndimage.label(grid, structure=np.ones((3, 3), bool))
    lab = labels[cj, ci]
    best = np.bincount(lab, weights=rr ** 3).argmax()
    keep = np.zeros(u.size, bool)
    keep[idx[lab == best]] = True
    return keep


def _envelope(u: np.ndarray, z: np.ndarray, r: np.ndarray, e0: float, p: float,
              nb: int) -> np.ndarray:
    """Exact per-bin maximum of the upper boundary of discs (centre (u, z), radius r).

    Bin k is [e0 + k p, e0 + (k + 1) p]; a disc whose nearest point to the bin is at
    horizontal distance d < r reaches z + sqrt(r^2 - d^2) in it. NaN where no disc.
    """
    env = np.full(nb, -np.inf)
    first = np.floor((u - r - e0) / p).astype(int)
    last = np.floor((u + r - e0) / p).astype(int)
    for off in range(int((last - first).max()) + 1 if u.size else 0):
        j = first + off
        m = (j <= last) & (j >= 0) & (j < nb)
        a = e0 + j[m] * p
        d = np.maximum.reduce([a - u[m], np.zeros(m.sum()), u[m] - a - p])
        ok = d < r[m]
        h = z[m][ok] + np.sqrt(r[m][ok] ** 2 - d[ok] ** 2)
        np.maximum.at(env, j[m][ok], h)
    env[~np.isfinite(env)] = np.nan
    return env


def _sector_discs(rho: np.ndarray, phi: np.ndarray, r: np.ndarray, start: float,
                  width: float) -> tuple[np.ndarray, np.ndarray]:
    """Spheres as discs in the (radius, z) half-plane of one azimuth sector.

    For a sphere whose centre angle lies in the sector [start, start + width] the disc
    is centred at its radius rho with its own radius. Otherwise it is the section of the
    ball by the half-plane of the nearest sector edge: centred at rho cos(d) with
    radius sqrt(r^2 - (rho sin d)^2), d the angle to that edge (NaN radius if the ball
    misses it). Either way the disc's upper boundary over a radial bin is the exact
    maximum height of the ball over that annular-sector cell.
    """
    psi = (phi - start) % (2 * np.pi)
    d = np.where(psi <= width, 0.0, np.minimum(psi - width, 2 * np.pi - psi))
    e2 = (rho * np.sin(d)) ** 2
    with np.errstate(invalid="ignore"):
        rs = np.where(e2 < r * r, np.sqrt(r * r - e2), np.nan)
    return rho * np.cos(d), rs


def _azimuth_deg(azimuth) -> float:
    named = {"front": 0.0, "side": 90.0}
    if isinstance(azimuth, str):
        if azimuth.lower() not in named:
            raise InputError(f"azimuth must be 'front', 'side' or an angle in degrees, "
                             f"got {azimuth!r}")
        return named[azimuth.lower()]
    try:
        phi = float(azimuth)
    except (TypeError, ValueError):
        raise InputError(f"azimuth must be 'front', 'side' or degrees, got {azimuth!r}"
                         ) from None
    if not math.isfinite(phi):
        raise InputError(f"azimuth must be finite, got {azimuth!r}")
    return phi


# ------------------------------------------------------------------------ profiles

def profile_from_particles(particles: Particles, bin_mm: float | None = None,
                           azimuth: str | float = "front", *,
                           axis_x_mm: float | None = None, atom_types=None,
                           z_max_mm: float | None = None,
                           remove_strays: bool = True) -> PileProfile:
    """Front silhouette of a pile: the upper boundary h(x) a camera would photograph.

    Orthographic projection onto the vertical plane spanned by the camera's horizontal
    axis e = (cos a, sin a, 0) and z. Each sphere is a disc of its radius in that plane,
    so h in a bin is the exact maximum of the discs' upper boundary over the bin (not
    just centre + r). ``azimuth='front'`` (a = 0) is a camera looking along +y, with x
    increasing to the right.

    Parameters
    ----------
    particles : Particles
        Snapshot (SI units; plate at z = 0).
    bin_mm : float, optional
        Bin width along x, mm. Default :func:`default_bin_mm` (half the median radius).
    azimuth : {'front', 'side'} or float
        Camera direction: 'front' = 0 deg (x), 'side' = 90 deg (y), or degrees.
    axis_x_mm : float, optional
        Pile axis along e in the simulation frame, mm. Default: volume-weighted
        centroid of the pile spheres (after stray removal).
    atom_types : int or sequence of int, optional
        Only spheres of these LIGGGHTS types (default: all).
    z_max_mm : float, optional
        Ignore spheres with centres above this height, mm (e.g. grains left in the
        funnel above its outlet).
    remove_strays : bool
        Drop grains not connected to the pile in the silhouette (see below).

    Returns
    -------
    PileProfile
        ``source='dump'``; bins centred at x = k * bin_mm (0 on the axis); NaN outside
        the pile. ``meta`` records the file, timestep, azimuth, counts and rule.

    Notes
    -----
    Stray rule: spheres whose projected spans are separated from the pile by an empty
    gap of at least one bin are dropped (grains bounced away on the plate); of the
    rest, only the 8-connected blob of the rasterised silhouette (pixel = bin_mm) with
    the most sphere volume is kept (drops airborne grains). Finally only the
    contiguous run of non-empty bins around the axis is returned.
    """
    p = _check_bin(bin_mm, particles)
    phi = math.radians(_azimuth_deg(azimuth))
    pos, r = _select(particles, atom_types, z_max_mm)
    u = pos[:, 0] * math.cos(phi) + pos[:, 1] * math.sin(phi)
    z = pos[:, 2]
    keep = (_silhouette_keep(u, z, r, p, anchor=axis_x_mm) if remove_strays
            else np.ones(u.size, bool))
    uk, zk, rk = u[keep], z[keep], r[keep]
    axis = float(np.average(uk, weights=rk ** 3)) if axis_x_mm is None else float(axis_x_mm)
    kmax = int(math.ceil(np.max(np.abs(np.r_[uk - rk, uk + rk] - axis)) / p)) + 1
    nb = 2 * kmax + 1
    h = _envelope(uk, zk, rk, axis - (kmax + 0.5) * p, p, nb)
    h = _central_run(h, kmax)
    x = (np.arange(nb) - kmax) * p
    meta = {"path": particles.meta.get("path"), "timestep": particles.timestep,
            "azimuth_deg": math.degrees(phi), "n_spheres": int(u.size),
            "n_kept": int(keep.sum()), "n_dropped": int(u.size - keep.sum()),
            "bin_rule": "given" if bin_mm is not None else "0.5 * median radius",
            "stray_rule": "silhouette blob" if remove_strays else "none"}
    return PileProfile(x_mm=x, h_mm=h, source="dump", resolution_mm=p, axis_x_mm=axis,
                       meta=meta)


def _central_run(h: np.ndarray, centre: int) -> np.ndarray:
    """NaN everything outside the contiguous finite run around index ``centre``."""
    fin = np.isfinite(h)
    if not fin.any():
        return h
    if not fin[centre]:
        idx = np.flatnonzero(fin)
        centre = int(idx[np.argmin(np.abs(idx - centre))])
    lo = centre
    while lo > 0 and fin[lo - 1]:
        lo -= 1
    hi = centre
    while hi < h.size - 1 and fin[hi + 1]:
        hi += 1
    out = np.full_like(h, np.nan)
    out[lo:hi + 1] = h[lo:hi + 1]
    return out


def azimuthal_profile(particles: Particles, bin_mm: float | None = None,
                      n_sectors: int = DEFAULT_SECTORS, *,
                      axis_xy_mm: tuple[float, float] | None = None, atom_types=None,
                      z_max_mm: float | None = None,
                      remove_strays: bool = True) -> PileProfile:
    """Azimuth-averaged pile profile, mirrored onto +-r so :func:`fit_flanks` applies.

    The plane around the axis is cut into ``n_sectors`` equal sectors and radial bins
    of ``bin_mm``. In each annular-sector cell the height is the exact maximum of the
    sphere surfaces over the cell (spheres reaching into the cell from a neighbouring
    sector count); beyond a sector's outermost grain the height is 0 (plate). The
    profile is the mean over sectors of these maxima (a sector with no grain in an
    inner cell is left out of that bin's mean).

    Parameters
    ----------
    particles : Particles
        Snapshot (SI units).
    bin_mm : float, optional
        Radial bin width, mm. Default :func:`default_bin_mm`.
    n_sectors : int
        Number of azimuth sectors (default 16).
    axis_xy_mm : (float, float), optional
        Pile axis (x, y) in the simulation frame, mm. Default: volume-weighted centroid
        of the spheres kept by the front and side stray rules.
    atom_types, z_max_mm, remove_strays
        As in :func:`profile_from_particles`; strays are removed per sector with the
        same silhouette rule applied in the sector's (r, z) half-plane.

    Returns
    -------
    PileProfile
        ``source='azimuthal'``, x_mm = -r..r at bin centres (+-(k + 0.5) bin_mm).
    """
    p = _check_bin(bin_mm, particles)
    if int(n_sectors) != n_sectors or n_sectors < 1:
        raise InputError(f"n_sectors must be a positive integer, got {n_sectors!r}")
    n_sectors = int(n_sectors)
    pos, r = _select(particles, atom_types, z_max_mm)
    x, y, z = pos[:, 0], pos[:, 1], pos[:, 2]
    if axis_xy_mm is None:
        keep = np.ones(x.size, bool)
        if remove_strays:
            keep = _silhouette_keep(x, z, r, p) & _silhouette_keep(y, z, r, p)
            if not keep.any():
                keep[:] = True
        w = r[keep] ** 3
        ax, ay = float(np.average(x[keep], weights=w)), float(np.average(y[keep], weights=w))
    else:
        ax, ay = (float(v) for v in axis_xy_mm)
    rho = np.hypot(x - ax, y - ay)
    phi = np.arctan2(y - ay, x - ax) % (2 * np.pi)
    width = 2 * np.pi / n_sectors
    envs = []
    used = np.zeros(x.size, bool)
    for s in range(n_sectors):
        u, rs = _sector_discs(rho, phi, r, s * width, width)
        m = np.flatnonzero(np.isfinite(rs) & (u + rs > 0))
        if m.size == 0:
            envs.append(np.zeros(0))  # no grain reaches this sector: the plate, height 0
            continue
        if remove_strays:
            m = m[_silhouette_keep(u[m], z[m], rs[m], p)]
        used[m] = True
        envs.append(_envelope(u[m], z[m], rs[m], 0.0, p,
                              int(math.ceil((u[m] + rs[m]).max() / p)) + 1))
    nb = max(e.size for e in envs) + 1
    table = np.zeros((n_sectors, nb))  # 0 = plate beyond a sector's outermost grain
    for s, env in enumerate(envs):
        fin = np.flatnonzero(np.isfinite(env))
        table[s, :fin[-1] + 1] = env[:fin[-1] + 1]
    n_kept = int(used.sum())
    count = np.isfinite(table).sum(axis=0)
    with np.errstate(invalid="ignore"):
        mean = np.where(count > 0, np.nansum(table, axis=0) / np.maximum(count, 1), np.nan)
    mean[mean <= 0] = np.nan  # beyond every sector's edge: no pile
    c = (np.arange(nb) + 0.5) * p
    meta = {"path": particles.meta.get("path"), "timestep": particles.timestep,
            "axis_y_mm": ay, "n_sectors": n_sectors, "n_spheres": int(x.size),
            "n_kept": int(n_kept), "n_dropped": int(x.size - n_kept),
            "bin_rule": "given" if bin_mm is not None else "0.5 * median radius"}
    return PileProfile(x_mm=np.r_[-c[::-1], c], h_mm=np.r_[mean[::-1], mean],
                       source="azimuthal", resolution_mm=p, axis_x_mm=ax, meta=meta)


# ----------------------------------------------------------------------------- fit

@dataclass(frozen=True)
class AORResult:
    """Angle of repose from straight fits of the two flanks of a pile profile.

    Slopes are dh/dx (mm/mm) of h = intercept + slope * x with x measured from the
    pile axis; a normal pile has slope_left > 0 and slope_right < 0. Angles in degrees,
    lengths in mm. ``window`` is the fit window as fractions of the pile height,
    ``window_mm`` the same in mm. ``warnings`` lists fallbacks (e.g. flat pile).
    """

    aor_deg: float
    aor_left_deg: float
    aor_right_deg: float
    stderr_deg: float
    stderr_left_deg: float
    stderr_right_deg: float
    r2_left: float
    r2_right: float
    slope_left: float
    slope_right: float
    intercept_left_mm: float
    intercept_right_mm: float
    n_points_left: int
    n_points_right: int
    pile_height_mm: float
    base_radius_mm: float
    base_radius_left_mm: float
    base_radius_right_mm: float
    window: tuple[float, float]
    window_mm: tuple[float, float]
    source: str
    resolution_mm: float
    warnings: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        """Plain-Python dict (floats, ints, str, lists); non-finite floats become None."""
        from ricecal.fileio import jsonable

        return jsonable(asdict(self))


def _line_fit(x: np.ndarray, h: np.ndarray) -> tuple[float, float, float, float]:
    """Least squares h = a + b x; returns a, b, r2, standard error of b."""
    xm, hm = x.mean(), h.mean()
    sxx = float(np.sum((x - xm) ** 2))
    b = float(np.sum((x - xm) * (h - hm)) / sxx)
    a = float(hm - b * xm)
    ssr = float(np.sum((h - a - b * x) ** 2))
    sst = float(np.sum((h - hm) ** 2))
    r2 = 1.0 - ssr / sst if sst > 0 else 1.0
    se = math.sqrt(ssr / (x.size - 2) / sxx)
    return a, b, r2, se


def fit_flanks(profile: PileProfile, window: tuple[float, float] | None = DEFAULT_WINDOW, *,
               min_points: int = 5) -> AORResult:
    """Fit straight lines to the left (x < 0) and right (x > 0) flanks of a profile.

    Only points with ``window[0] * H <= h <= window[1] * H`` (H = pile height, the
    profile maximum) are fitted, which excludes the rounded apex and the toe. If a
    flank has fewer than ``min_points`` points in the window and most of the others lie
    above it (a flat pile whose boundary is nearly all at the apex height), that whole
    flank is fitted instead and a warning is recorded, so flat piles give a small angle
    rather than an error.

    Parameters
    ----------
    profile : PileProfile
        From a dump, an azimuthal average or a photo; x = 0 on the pile axis.
    window : (float, float), optional
        Fit window as fractions of the pile height, 0 <= lo < hi <= 1. Default (and
        ``None``): :data:`DEFAULT_WINDOW` = (0.2, 0.8).
    min_points : int
        Minimum number of points per flank (>= 3).

    Returns
    -------
    AORResult

    Raises
    ------
    InputError
        Invalid window or min_points.
    ResultError
        Empty profile, a flank with fewer than ``min_points`` points (pile too small), or
        a window with too few points and most points below it (outlier maximum).
    """
    if window is None:
        window = DEFAULT_WINDOW
    try:
        lo, hi = (float(w) for w in window)
    except (TypeError, ValueError):
        raise InputError(f"fit window must be two fractions (lo, hi), got {window!r}"
                         ) from None
    if not (0.0 <= lo < hi <= 1.0):
        raise InputError(f"fit window {window!r} must satisfy 0 <= lo < hi <= 1 "
                         "(fractions of the pile height, e.g. (0.2, 0.8))")
    if int(min_points) != min_points or min_points < 3:
        raise InputError(f"min_points must be an integer >= 3, got {min_points!r}")
    src = profile.meta.get("path") or profile.source
    x, h = profile.x_mm, profile.h_mm
    ok = np.isfinite(x) & np.isfinite(h) & (h > 0)
    height = float(h[ok].max()) if ok.any() else 0.0
    if height <= 0:
        raise ResultError(f"{src}: the pile profile is empty (no height above the plate); "
                          "check that the pile settled on the plate and the dump/photo "
                          "is the right one")
    fits = {}
    warns = []
    for side, mask in (("left", ok & (x < 0)), ("right", ok & (x > 0))):
        if mask.sum() < min_points:
            raise ResultError(f"{src}: pile too small to fit: {int(mask.sum())} profile "
                              f"points on the {side} flank, need >= {min_points}; use "
                              "more grains, a smaller bin/pixel size, or check the axis")
        sel = mask & (h >= lo * height) & (h <= hi * height)
        if sel.sum() < min_points:
            above = int((mask & (h > hi * height)).sum())
            below = int((mask & (h < lo * height)).sum())
            if below > above:
                raise ResultError(
                    f"{src}: no usable points in the fit window on the {side} flank: "
                    f"{int(sel.sum())} points within {lo:g}-{hi:g} of the pile height "
                    f"{height:.3g} mm, {below} below it; the maximum looks like an "
                    "outlier (stray grain?) -- remove it or widen the window")
            msg = (f"{side} flank: only {int(sel.sum())} points within {lo:g}-{hi:g} of "
                   f"the pile height {height:.3g} mm; fitted the whole flank (flat pile?)")
            log.warning("%s: %s", src, msg)
            warns.append(msg)
            sel = mask
        xs, hs = x[sel], h[sel]
        if np.ptp(xs) == 0:
            raise ResultError(f"{src}: {side} flank points all at one x; cannot fit")
        a, b, r2, se = _line_fit(xs, hs)
        extent = float(np.max(np.abs(x[mask]))) + 0.5 * profile.resolution_mm
        fits[side] = (a, b, r2, se, int(sel.sum()), extent)
    (al, bl, r2l, sel_, nl, el), (ar, br, r2r, ser, nr, er) = fits["left"], fits["right"]
    aor_l, aor_r = math.degrees(math.atan(bl)), math.degrees(math.atan(-br))
    sd_l = math.degrees(sel_ / (1 + bl * bl))
    sd_r = math.degrees(ser / (1 + br * br))
    return AORResult(
        aor_deg=0.5 * (aor_l + aor_r), aor_left_deg=aor_l, aor_right_deg=aor_r,
        stderr_deg=0.5 * math.hypot(sd_l, sd_r), stderr_left_deg=sd_l, stderr_right_deg=sd_r,
        r2_left=r2l, r2_right=r2r, slope_left=bl, slope_right=br,
        intercept_left_mm=al, intercept_right_mm=ar, n_points_left=nl, n_points_right=nr,
        pile_height_mm=height, base_radius_mm=0.5 * (el + er), base_radius_left_mm=el,
        base_radius_right_mm=er, window=(lo, hi), window_mm=(lo * height, hi * height),
        source=profile.source, resolution_mm=float(profile.resolution_mm),
        warnings=tuple(warns))


def measure_aor(source: str | Path | Particles, method: str = "front",
                window: tuple[float, float] = DEFAULT_WINDOW, bin_mm: float | None = None,
                **profile_kwargs) -> AORResult:
    """Read (if a path), build the profile and fit: one call from dump to AOR.

    Parameters
    ----------
    source : path or Particles
        Dump/VTU file (see :func:`ricecal.measure.dumpio.read_particles`) or a snapshot.
    method : {'front', 'side', 'azimuthal'}
        Front/side silhouette (:func:`profile_from_particles`) or
        :func:`azimuthal_profile`.
    window, bin_mm, **profile_kwargs
        Passed on to :func:`fit_flanks` and the profile function.
    """
    particles = source if isinstance(source, Particles) else read_particles(source)
    if method == "azimuthal":
        profile = azimuthal_profile(particles, bin_mm, **profile_kwargs)
    elif method in ("front", "side"):
        profile = profile_from_particles(particles, bin_mm, method, **profile_kwargs)
    else:
        raise InputError(f"method must be 'front', 'side' or 'azimuthal', got {method!r}")
    return fit_flanks(profile, window)
