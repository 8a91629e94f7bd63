"""Grain geometry: measured L/B/T, the paper's ellipsoid model and its multi-sphere clump.

The paper ("Numerical model construction", Table 1) models a white rice grain as an
axisymmetric (prolate) ellipsoid with long axis D_L = L (Eq. 1) and short axis
D_S = (B + T)/2 (Eq. 2), compares shapes by sphericity S_p = (L B T)^(1/3) / L (Eq. 3),
and fills the ellipsoid with 9 (HWR) or 7 (DWR) spheres.

Table 1 is not consistent with Eq. 2 and Eq. 3 for its own means. From the printed
means, Eq. 2 gives D_S = 1.84 mm for HWR (printed 1.98) and 2.245 mm for DWR (printed
2.45), and Eq. 3 gives S_p = 0.416 for HWR (printed 0.44); DWR S_p = 0.540 matches. The
HWR row's printed D_S and S_p would match if (B + T)/2 were 1.98 mm (e.g. T = B = 1.98 gives
S_p = 0.438). Averaging per grain does not explain the gap at the Table 1 spreads. This module
follows Eq. 1-3 as written. To use a printed D_S instead, build
``Ellipsoid(long_axis_mm, short_axis_mm)`` directly.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ricecal.errors import ConfigError, InputError

log = logging.getLogger(__name__)

#: Accepted CSV headers (case-insensitive) for each canonical column, long name first.
CSV_COLUMNS = {"length_mm": ("length_mm", "l"), "width_mm": ("width_mm", "b"),
               "thickness_mm": ("thickness_mm", "t")}
#: Default bound on |clump volume / ellipsoid volume - 1| in :func:`build_clump`.
#: The errors measured with inscribed spheres are: HWR 7 spheres -10.9 %, 9 spheres -7.1 %,
#: 11 spheres -4.9 %; DWR 5 spheres -9.0 %, 7 spheres -4.9 %. So the paper's fillings pass.
MAX_VOLUME_ERROR = 0.10
_GL_X, _GL_W = np.polynomial.legendre.leggauss(3)  # exact for polynomials of degree <= 5
#: 3-point Gauss-Hermite quadrature of a standard normal: (class name, z in sd, number weight).
#: Exact for the mean and variance (and every moment up to the 5th) of a normal size distribution.
HERMITE3 = (("small", -math.sqrt(3.0), 1.0 / 6.0), ("mean", 0.0, 2.0 / 3.0), ("large", math.sqrt(3.0), 1.0 / 6.0))
#: Smallest accepted size-class dimension, as a share of the mean dimension.
MIN_CLASS_SHARE = 0.4
#: Accepted range of the mass fraction of broken grains.
BROKEN_FRACTION_RANGE = (0.0, 0.6)
#: Accepted range of a broken piece's length as a share of the whole grain's length.
BROKEN_SHARE_RANGE = (0.3, 0.9)


def _number(value, name: str, where: str, *, unit: str = "length in mm", allow_zero: bool = False) -> float:
    """Return ``value`` as a finite float > 0 (>= 0 if ``allow_zero``), else InputError."""
    try:
        if isinstance(value, bool):
            raise TypeError
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{where}: {name} = {value!r} is not a number; give a {unit}") from None
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        need = "non-negative" if allow_zero else "positive"
        raise InputError(f"{where}: {name} = {value!r} must be a finite, {need} {unit}")
    return v


def sphericity(length_mm, width_mm, thickness_mm):
    """Sphericity S_p = (L B T)^(1/3) / L (paper Eq. 3), dimensionless.

    Parameters
    ----------
    length_mm, width_mm, thickness_mm : float or array_like
        Grain length L, width B and thickness T, mm (any common unit works).

    Returns
    -------
    float or numpy.ndarray
        S_p; a float for scalar input.
    """
    L, B, T = (np.asarray(v, dtype=float) for v in (length_mm, width_mm, thickness_mm))
    if not (np.all(L > 0) and np.all(B > 0) and np.all(T > 0)):
        raise InputError("sphericity: L, B and T must all be positive lengths; check the inputs")
    sp = np.cbrt(L * B * T) / L
    return float(sp) if sp.ndim == 0 else sp


@dataclass(frozen=True)
class GrainDims:
    """Mean grain dimensions, mm, with optional sample standard deviations.

    Parameters
    ----------
    length_mm, width_mm, thickness_mm : float
        Mean length L, width B and thickness T, mm. L must be the longest dimension;
        B >= T is not required.
    length_sd_mm, width_sd_mm, thickness_sd_mm : float or None
        Sample standard deviations (ddof = 1), mm, or None if unknown.
    n_grains : int or None
        Number of grains measured, or None when the means are given rather than measured.
    """

    length_mm: float
    width_mm: float
    thickness_mm: float
    length_sd_mm: float | None = None
    width_sd_mm: float | None = None
    thickness_sd_mm: float | None = None
    n_grains: int | None = None

    def __post_init__(self) -> None:
        for name in ("length_mm", "width_mm", "thickness_mm"):
            object.__setattr__(self, name, _number(getattr(self, name), name, "GrainDims"))
        for name in ("length_sd_mm", "width_sd_mm", "thickness_sd_mm"):
            if getattr(self, name) is not None:
                sd = _number(getattr(self, name), name, "GrainDims", allow_zero=True)
                object.__setattr__(self, name, sd)
        n = self.n_grains
        if n is not None and (isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1):
            raise InputError(f"GrainDims: n_grains = {n!r} must be a positive integer or None")
        if self.length_mm < max(self.width_mm, self.thickness_mm):
            raise InputError(
                f"GrainDims: length_mm = {self.length_mm} is not the longest dimension "
                f"(width_mm = {self.width_mm}, thickness_mm = {self.thickness_mm}); "
                "L must be the grain length: check that the values are not swapped")

    @property
    def short_axis_mm(self) -> float:
        """D_S = (B + T)/2, mm (paper Eq. 2)."""
        return 0.5 * (self.width_mm + self.thickness_mm)

    @property
    def has_spread(self) -> bool:
        """True if any of the three standard deviations is given and > 0 (a polydisperse sample)."""
        return any((sd or 0.0) > 0.0 for sd in (self.length_sd_mm, self.width_sd_mm, self.thickness_sd_mm))

    @property
    def sphericity(self) -> float:
        """S_p of the mean dimensions (Eq. 3). This differs slightly from the mean of per-grain S_p."""
        return sphericity(self.length_mm, self.width_mm, self.thickness_mm)

    @classmethod
    def from_csv(cls, path) -> GrainDims:
        """Means and sample standard deviations of the grains in a CSV (see :func:`grains_table`)."""
        df = grains_table(path)
        m, s = df.mean(), df.std(ddof=1)
        return cls(m["length_mm"], m["width_mm"], m["thickness_mm"],
                   s["length_mm"], s["width_mm"], s["thickness_mm"], n_grains=len(df))


def _canonical(df: pd.DataFrame, where: str) -> pd.DataFrame:
    """Return the L/B/T columns of ``df``, renamed to canonical, checked and converted to floats."""
    heads = {str(c).strip().lower(): c for c in df.columns}
    out = {}
    for canon, aliases in CSV_COLUMNS.items():
        found = [heads[a] for a in aliases if a in heads]
        if not found:
            raise InputError(f"{where}: no column {canon!r} (or {aliases[1].upper()!r}); "
                             f"the columns are {list(map(str, df.columns))}. Add a header line "
                             "length_mm,width_mm,thickness_mm (or L,B,T)")
        if len(found) > 1:
            raise InputError(f"{where}: both {found[0]!r} and {found[1]!r} give {canon}; keep one")
        raw = df[found[0]]
        vals = pd.to_numeric(raw, errors="coerce").astype(float)
        bad = ~np.isfinite(vals.to_numpy()) | (vals.to_numpy() <= 0)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            cell = raw.iloc[i]
            empty = pd.isna(cell) or str(cell).strip() == ""
            what = "is empty" if empty else f"= {cell!r} is not a positive number"
            raise InputError(f"{where}: column {found[0]!r}, data row {i + 1} {what}; "
                             f"every grain needs a positive {canon} in mm ({int(bad.sum())} bad cell(s))")
        out[canon] = vals.to_numpy()
    table = pd.DataFrame(out)
    if len(table) < 2:
        raise InputError(f"{where}: {len(table)} grain(s); at least 2 are needed for a standard deviation")
    swapped = np.flatnonzero(table["length_mm"] < table[["width_mm", "thickness_mm"]].max(axis=1))
    if swapped.size:
        raise InputError(f"{where}: column 'length_mm' is not the longest dimension in data row(s) "
                         f"{(swapped + 1).tolist()[:10]}; check for swapped columns")
    mean_l = table["length_mm"].mean()
    if not 0.5 <= mean_l <= 50.0:
        log.warning("%s: mean length %.4g mm is unusual for grain; are the values in mm?", where, mean_l)
    return table


def grains_table(path) -> pd.DataFrame:
    """Per-grain dimensions from a CSV, one grain per row, mm.

    Parameters
    ----------
    path : str or os.PathLike
        CSV with header ``length_mm,width_mm,thickness_mm`` (or ``L,B,T``, any case; other
        columns are ignored). Lines starting with ``#`` are comments.

    Returns
    -------
    pandas.DataFrame
        Float columns ``length_mm``, ``width_mm``, ``thickness_mm``, one row per grain, in file order.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"grain CSV {str(p)!r} does not exist or is not a file; check the path")
    try:
        raw = pd.read_csv(p, comment="#", dtype=str, skipinitialspace=True, keep_default_na=False)
    except pd.errors.EmptyDataError:
        raise InputError(f"{p}: the grain CSV is empty; write a header and one row per grain") from None
    except (pd.errors.ParserError, UnicodeDecodeError) as exc:
        raise InputError(f"{p}: cannot be read as CSV ({exc}); fix the file") from None
    raw = raw.replace("", np.nan)
    return _canonical(raw, str(p))


def summary_table(df: pd.DataFrame) -> pd.DataFrame:
    """Table 1 of the paper for one variety: mean and sample sd of L, B, T, D_S and S_p.

    D_S (Eq. 2) and S_p (Eq. 3) are computed per grain before averaging.

    Parameters
    ----------
    df : pandas.DataFrame
        Per-grain dimensions, mm, as from :func:`grains_table` (``L,B,T`` headers accepted).

    Returns
    -------
    pandas.DataFrame
        Index ``["mean", "sd"]``; columns ``L_mm, B_mm, T_mm, D_S_mm`` (mm) and ``S_p`` (-).
    """
    if not isinstance(df, pd.DataFrame):
        raise InputError(f"summary_table: expected a pandas DataFrame of grains, got {type(df).__name__}")
    g = _canonical(df, "summary_table")
    per = pd.DataFrame({
        "L_mm": g["length_mm"], "B_mm": g["width_mm"], "T_mm": g["thickness_mm"],
        "D_S_mm": 0.5 * (g["width_mm"] + g["thickness_mm"]),
        "S_p": sphericity(g["length_mm"], g["width_mm"], g["thickness_mm"]),
    })
    return pd.DataFrame({"mean": per.mean(), "sd": per.std(ddof=1)}).T


@dataclass(frozen=True)
class Ellipsoid:
    """Axisymmetric prolate ellipsoid grain model, long axis along x.

    Parameters
    ----------
    long_axis_mm : float
        Full long axis D_L = L, mm (Eq. 1).
    short_axis_mm : float
        Full short axis D_S = (B + T)/2, mm (Eq. 2); must not exceed ``long_axis_mm``.
    """

    long_axis_mm: float
    short_axis_mm: float

    def __post_init__(self) -> None:
        for name in ("long_axis_mm", "short_axis_mm"):
            object.__setattr__(self, name, _number(getattr(self, name), name, "Ellipsoid"))
        if self.short_axis_mm > self.long_axis_mm:
            raise InputError(f"Ellipsoid: short_axis_mm = {self.short_axis_mm} exceeds long_axis_mm = "
                             f"{self.long_axis_mm}; the grain length D_L must be the long axis")

    @classmethod
    def from_dims(cls, dims: GrainDims) -> Ellipsoid:
        """Ellipsoid of Eq. 1-2: D_L = L, D_S = (B + T)/2."""
        return cls(dims.length_mm, dims.short_axis_mm)

    @property
    def semi_axes_mm(self) -> tuple[float, float]:
        """Semi-axes (a, b) = (D_L/2, D_S/2), mm."""
        return 0.5 * self.long_axis_mm, 0.5 * self.short_axis_mm

    @property
    def volume_mm3(self) -> float:
        """Volume (4/3) pi a b^2, mm^3."""
        a, b = self.semi_axes_mm
        return 4.0 / 3.0 * math.pi * a * b * b

    def inscribed_radius_mm(self, x_mm):
        """Radius of the largest sphere centred on the axis at x that lies inside, mm.

        If ``|x| <= a - b^2/a``, the sphere touches the side and ``r = b sqrt(1 - x^2/(a^2 - b^2))``.
        Otherwise the tip (a, 0, 0) is nearest and ``r = a - |x|``. The two cases agree at the
        switch, where r = b^2/a. Outside ``|x| < a`` the result is 0.
        """
        a, b = self.semi_axes_mm
        x = np.abs(np.asarray(x_mm, dtype=float))
        r = np.clip(a - x, 0.0, None)  # tip case; the only case for a sphere (a == b)
        if a > b:
            side = b * np.sqrt(np.clip(1.0 - x * x / (a * a - b * b), 0.0, None))
            r = np.where(x <= a - b * b / a, side, r)
        return float(r) if r.ndim == 0 else r


def axial_envelope(centres: np.ndarray, radii: np.ndarray) -> list[tuple[float, float, float, float]]:
    """Split the axis into pieces (x0, x1, c, r) where sphere (c, r) has the widest cross-section.

    Collinear spheres have concentric cross-sections, so the union's cross-section at x is the
    disc of radius^2 = max_i (r_i^2 - (x - c_i)^2). Any two parabolas cross at one x at most.
    So taking every crossing and every sphere end as a breakpoint leaves one widest sphere per piece.
    """
    bps = [*(centres - radii), *(centres + radii)]
    for i in range(len(centres)):
        for j in range(i + 1, len(centres)):
            dc = centres[j] - centres[i]
            if dc != 0.0:
                bps.append(0.5 * (centres[i] + centres[j]) + (radii[i] ** 2 - radii[j] ** 2) / (2.0 * dc))
    lo, hi = float(np.min(centres - radii)), float(np.max(centres + radii))
    bps = np.unique(np.clip(bps, lo, hi))
    pieces = []
    for x0, x1 in zip(bps[:-1], bps[1:]):
        f = radii ** 2 - (0.5 * (x0 + x1) - centres) ** 2
        k = int(np.argmax(f))
        if f[k] > 0.0:
            pieces.append((float(x0), float(x1), float(centres[k]), float(radii[k])))
    return pieces


def _two_product(a: float, b: float) -> tuple[float, float]:
    """a b = p + e exactly (Dekker's product with Veltkamp's split; no overflow at these magnitudes)."""
    p = a * b
    c = 134217729.0 * a  # 2^27 + 1
    ah = c - (c - a)
    c = 134217729.0 * b
    bh = c - (c - b)
    al, bl = a - ah, b - bh
    return p, ((ah * bh - p) + ah * bl + al * bh) + al * bl


def _dot3(a: np.ndarray, b: np.ndarray) -> float:
    """Three-point dot product in one fixed order, the same bits on every CPU: fma(a2, b2, fma(a1, b1, a0 b0)).

    ``np.dot`` hands this to BLAS, whose kernel depends on the CPU: OpenBLAS's AVX-512 kernel sums
    with fused multiply-adds in this order, its AVX2 kernel adds the rounded products. The last bit
    of a clump's volume moved its optimised radii, hence ``clump.txt``, the deck and every
    state-point hash, between an Intel AVX-512 machine and an AMD one. This is the AVX-512 order,
    which the runs before 2026-12-17 were made with, done exactly: each multiply-add is rounded once
    (the exact product as two floats, then ``math.fsum``, which rounds the exact sum; Python 3.11
    has no ``math.fma``).
    """
    acc = float(a[0]) * float(b[0])
    for x, y in ((a[1], b[1]), (a[2], b[2])):
        p, e = _two_product(float(x), float(y))
        acc = math.fsum((p, e, acc))
    return acc


@dataclass(frozen=True)
class Clump:
    """Multi-sphere grain: spheres centred on the x axis of the grain frame.

    Parameters
    ----------
    centres_mm : sequence of float
        Sphere centre x coordinates, mm (y = z = 0). Stored as a tuple.
    radii_mm : sequence of float
        Sphere radii, mm. Stored as a tuple.
    ellipsoid : Ellipsoid or None
        The shape the clump approximates, used for :attr:`volume_error`.
    """

    centres_mm: tuple[float, ...]
    radii_mm: tuple[float, ...]
    ellipsoid: Ellipsoid | None = None

    def __post_init__(self) -> None:
        c = np.asarray(self.centres_mm, dtype=float).reshape(-1)
        r = np.asarray(self.radii_mm, dtype=float).reshape(-1)
        if c.size == 0 or c.size != r.size:
            raise InputError(f"Clump: {c.size} centres and {r.size} radii; give one radius per centre (>= 1)")
        if not (np.all(np.isfinite(c)) and np.all(np.isfinite(r)) and np.all(r > 0)):
            raise InputError("Clump: centres must be finite and radii finite and positive (mm)")
        object.__setattr__(self, "centres_mm", tuple(map(float, c)))
        object.__setattr__(self, "radii_mm", tuple(map(float, r)))

    @property
    def n_spheres(self) -> int:
        """Number of spheres."""
        return len(self.radii_mm)

    @property
    def centres_xyz_mm(self) -> np.ndarray:
        """(N, 3) centre coordinates, mm (a fresh array)."""
        xyz = np.zeros((self.n_spheres, 3))
        xyz[:, 0] = self.centres_mm
        return xyz

    def _moments(self) -> tuple[float, float, float, float]:
        """Integrals along x of rho^2, rho^2 x, rho^2 x^2 and rho^4, mm^(3..5); rho = union section radius."""
        m = np.zeros(4)
        for x0, x1, c, r in axial_envelope(np.array(self.centres_mm), np.array(self.radii_mm)):
            x = 0.5 * (x1 - x0) * _GL_X + 0.5 * (x0 + x1)
            w = 0.5 * (x1 - x0) * _GL_W
            rho2 = r * r - (x - c) ** 2
            m += [_dot3(w, rho2), _dot3(w, rho2 * x), _dot3(w, rho2 * x * x), _dot3(w, rho2 * rho2)]
        return tuple(float(v) for v in m)

    @property
    def volume_mm3(self) -> float:
        """Volume of the union of the spheres (overlaps counted once), mm^3.

        Integrated analytically piece by piece along the axis (3-point Gauss-Legendre,
        exact for these quadratics), so exact up to float rounding (~1e-14 relative).
        """
        return math.pi * self._moments()[0]

    @property
    def centroid_x_mm(self) -> float:
        """x of the union's centre of volume (the centre of mass at uniform density), mm."""
        v0, v1, _, _ = self._moments()
        return v1 / v0

    @property
    def volume_error(self) -> float | None:
        """Clump volume / ellipsoid volume - 1 (negative: the clump is smaller); None without an ellipsoid."""
        return None if self.ellipsoid is None else self.volume_mm3 / self.ellipsoid.volume_mm3 - 1.0

    def mass_kg(self, density_kg_m3: float) -> float:
        """Mass of the union at particle density ``density_kg_m3`` (kg/m^3), kg."""
        rho = _number(density_kg_m3, "density_kg_m3", "Clump.mass_kg", unit="density in kg/m^3")
        return rho * self.volume_mm3 * 1e-9

    def principal_inertia_kg_m2(self, density_kg_m3: float) -> tuple[float, float, float]:
        """Principal moments of inertia (I_xx axial, I_yy, I_zz) about the centre of mass, kg m^2."""
        rho = _number(density_kg_m3, "density_kg_m3", "Clump.principal_inertia_kg_m2",
                      unit="density in kg/m^3")
        v0, _, v2, v4 = self._moments()  # disc of radius^2 rho2: area pi rho2, polar moment pi rho2^2/2
        xc = self.centroid_x_mm
        i_axial = rho * math.pi * v4 / 2.0 * 1e-15
        i_trans = rho * math.pi * (v4 / 4.0 + v2 - xc * xc * v0) * 1e-15
        return i_axial, i_trans, i_trans

    def write_multisphere(self, path, *, header: bool = True) -> Path:
        """Write the spheres file of ``fix particletemplate/multisphere ... spheres file F scale 1``.

        One line ``x y z r`` per sphere, in metres, formatted ``%.9e``. LIGGGHTS's clump-file reader
        (``InputMultisphere::clmpfile`` via ``Input::parse_nonlammps``, src/input.cpp) strips everything
        from ``#`` and skips lines left empty, so the header lines start with ``#``. They contain no
        quotes and do not end in ``&``, which would continue the line. Pass ``nspheres``
        = :attr:`n_spheres` in the fix. LIGGGHTS moves the centre of mass to the origin itself.

        Returns
        -------
        pathlib.Path
            The file written (parent directories are created).
        """
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        lines = []
        if header:
            err = self.volume_error
            # the header is in the clump file, so in every run identity: keep its words (the old module name too)
            lines.append(f"# ricecal.grain clump: {self.n_spheres} spheres, columns x y z r in m (SI)")
            lines.append(f"# union volume {self.volume_mm3 * 1e-9:.9e} m3" +
                         ("" if err is None else f", volume error vs ellipsoid {err:+.6f}"))
        for c, r in zip(self.centres_mm, self.radii_mm):
            lines.append(f"{c * 1e-3 + 0.0:.9e} {0.0:.9e} {0.0:.9e} {r * 1e-3:.9e}")
        p.write_text("\n".join(lines) + "\n", encoding="ascii")
        return p


def read_multisphere(path) -> np.ndarray:
    """Read a multisphere spheres file as LIGGGHTS does: (N, 4) array of x, y, z, r in metres."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"multisphere file {str(p)!r} does not exist; check the path")
    rows = []
    for lineno, line in enumerate(p.read_text(encoding="ascii", errors="replace").splitlines(), 1):
        words = line.split("#", 1)[0].split()
        if not words:
            continue
        try:
            if len(words) < 4:
                raise ValueError
            rows.append([float(w) for w in words[:4]])
        except ValueError:
            raise InputError(f"{p}: line {lineno} {line!r} is not 'x y z r' in m; fix the line") from None
    if not rows:
        raise InputError(f"{p}: no sphere lines; the file needs one 'x y z r' line per sphere")
    return np.array(rows)


def build_clump(ellipsoid: Ellipsoid, n_spheres: int, *, max_volume_error: float = MAX_VOLUME_ERROR) -> Clump:
    """Fill an ellipsoid with ``n_spheres`` spheres on its long axis, all inside it.

    The centres are ``linspace(-s, s, n)``. Each radius is the largest that fits,
    :meth:`Ellipsoid.inscribed_radius_mm`. The outer centre s is chosen to minimise
    |volume error| (coarse grid, then bounded Brent). All inscribed, the clump is always
    smaller than the ellipsoid. For HWR-9 and DWR-7, a search over free symmetric positions
    from random starts ended at uniform spacing (same volume to 1e-12). So uniform spacing
    loses nothing there. The result is deterministic.

    Parameters
    ----------
    ellipsoid : Ellipsoid
        Shape to fill.
    n_spheres : int
        Number of spheres, >= 1.
    max_volume_error : float
        Largest accepted |volume error|; default :data:`MAX_VOLUME_ERROR` (10 %).

    Returns
    -------
    Clump
        With ``ellipsoid`` set; the volume error is logged at INFO.
    """
    if not isinstance(ellipsoid, Ellipsoid):
        raise InputError(f"build_clump: expected an Ellipsoid, got {type(ellipsoid).__name__}")
    if isinstance(n_spheres, bool) or not isinstance(n_spheres, (int, np.integer)) or n_spheres < 1:
        raise InputError(f"build_clump: n_spheres = {n_spheres!r} must be an integer >= 1 "
                         "(the paper uses HWR 9, DWR 7)")
    bound = _number(max_volume_error, "max_volume_error", "build_clump", unit="fraction (0.1 = 10 %)")
    n = int(n_spheres)
    a, _ = ellipsoid.semi_axes_mm
    offsets = np.arange(n) - (n - 1) / 2.0  # exactly symmetric; the middle one is 0.0 for odd n

    def clump(s: float) -> Clump:
        c = offsets * (2.0 * s / (n - 1)) if n > 1 else offsets
        return Clump(c, ellipsoid.inscribed_radius_mm(c), ellipsoid)

    if n == 1:
        best = clump(0.0)
    else:
        s_max = a * (1.0 - 1e-6)  # the outer spheres keep a positive radius
        grid = np.linspace(0.0, s_max, 201)
        vols = [clump(s).volume_mm3 for s in grid]
        k = int(np.argmax(vols))
        lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
        from scipy import optimize  # imported here: keeps `ricecal run` start-up fast

        res = optimize.minimize_scalar(lambda s: -clump(s).volume_mm3, bounds=(lo, hi),
                                       method="bounded", options={"xatol": 1e-10 * a})
        best = clump(float(res.x)) if -res.fun >= vols[k] else clump(float(grid[k]))
    err = best.volume_error
    log.info("clump of %d spheres in ellipsoid %.4g x %.4g mm: volume error %+.3f %%, radii %.4g-%.4g mm",
             n, ellipsoid.long_axis_mm, ellipsoid.short_axis_mm, 100 * err,
             min(best.radii_mm), max(best.radii_mm))
    if abs(err) > bound:
        raise InputError(f"build_clump: {n} spheres give a volume error of {100 * err:+.1f} %, beyond the "
                         f"bound {100 * bound:.1f} %; use more spheres or raise max_volume_error")
    return best


# ---------------------------------------------------------------- grain mixtures

@dataclass(frozen=True)
class GrainTemplate:
    """One clump template of a grain mixture (one ``fix particletemplate/multisphere``).

    Parameters
    ----------
    name : str
        ``mean``, ``small``, ``large`` (size classes) or ``broken``.
    clump : Clump
        The multisphere clump, with the ellipsoid it fills.
    mass_fraction : float
        Share of the poured mass in this template, 0 < f <= 1 (what
        ``fix particledistribution/discrete`` takes).
    """

    name: str
    clump: Clump
    mass_fraction: float


def size_classes(dims: GrainDims, *, min_share: float = MIN_CLASS_SHARE) -> tuple[tuple[str, Ellipsoid, float], ...]:
    """Three size classes of a normal size distribution (3-point Gauss-Hermite quadrature).

    The dimensions are taken as perfectly correlated: class ``z`` has
    ``L + z sd_L``, ``B + z sd_B``, ``T + z sd_T`` with z in (-sqrt(3), 0, +sqrt(3)) and
    number weights (1/6, 2/3, 1/6) (:data:`HERMITE3`). A missing sd counts as 0.

    Parameters
    ----------
    dims : GrainDims
        Means and standard deviations, mm.
    min_share : float
        Smallest accepted class dimension as a share of its mean (default 0.4).

    Returns
    -------
    tuple of (str, Ellipsoid, float)
        Class name, its ellipsoid (D_L = L_i, D_S = (B_i + T_i)/2, mm) and its number weight,
        from small to large.

    Raises
    ------
    ConfigError
        Keyed by the GrainDims field (``length_sd_mm``, ...) whose sd makes a class dimension
        <= 0 or below ``min_share`` of the mean, or makes a class wider than long.
    """
    out = []
    for name, z, weight in HERMITE3:
        sizes = {}
        for dim in ("length", "width", "thickness"):
            mean, sd = getattr(dims, f"{dim}_mm"), getattr(dims, f"{dim}_sd_mm") or 0.0
            size = mean + z * sd
            if size <= 0.0 or size < min_share * mean:
                raise ConfigError(f"{dim}_sd_mm", f"= {sd:g} mm is too large for the mean {mean:g} mm: the {name} "
                                  f"size class (mean {z:+.3f} sd) would be {size:.3g} mm, under "
                                  f"{100 * min_share:.0f} % of the mean; the sd must be at most "
                                  f"{(1 - min_share) * mean / math.sqrt(3.0):.3g} mm")
            sizes[dim] = size
        short = 0.5 * (sizes["width"] + sizes["thickness"])
        if short > sizes["length"]:
            raise ConfigError("length_sd_mm", f"the {name} size class would be wider ((B+T)/2 = {short:.3g} mm) "
                              f"than long ({sizes['length']:.3g} mm); lower width_sd_mm/thickness_sd_mm")
        out.append((name, Ellipsoid(sizes["length"], short), weight))
    return tuple(out)


def broken_ellipsoid(whole: Ellipsoid, length_share: float) -> Ellipsoid:
    """The ellipsoid of a broken grain: D_L = share x D_L of the whole grain, the same D_S.

    Parameters
    ----------
    whole : Ellipsoid
        The whole grain, mm.
    length_share : float
        Length of the broken piece as a share of the whole grain's length.

    Raises
    ------
    ConfigError
        Keyed ``broken_length_share`` if the piece would be shorter than it is wide.
    """
    long_axis = length_share * whole.long_axis_mm
    if long_axis < whole.short_axis_mm:
        lowest = whole.short_axis_mm / whole.long_axis_mm
        raise ConfigError("broken_length_share", f"= {length_share:g} makes a broken piece {long_axis:.3g} mm long, "
                          f"shorter than its width D_S = {whole.short_axis_mm:.3g} mm; use at least {lowest:.3f}")
    return Ellipsoid(long_axis, whole.short_axis_mm)


def mass_weights(number_weights, volumes_mm3) -> tuple[float, ...]:
    """Mass fractions of templates of equal density from their number weights: w_i V_i / sum_j w_j V_j.

    Parameters
    ----------
    number_weights : sequence of float
        Number share of each template (any positive scale).
    volumes_mm3 : sequence of float
        Volume of each template, mm^3 (any common unit).

    Returns
    -------
    tuple of float
        Mass fractions summing to 1.
    """
    products = [float(w) * float(v) for w, v in zip(number_weights, volumes_mm3)]
    total = sum(products)
    return tuple(p / total for p in products)


def number_fractions(mass_fractions, masses) -> tuple[float, ...]:
    """Number fractions of templates from their mass fractions: (f_i / m_i) / sum_j (f_j / m_j).

    Parameters
    ----------
    mass_fractions : sequence of float
        Mass share of each template.
    masses : sequence of float
        Mass of one grain of each template (any common unit).

    Returns
    -------
    tuple of float
        Number fractions summing to 1 (exactly 1.0 for one template).
    """
    per_mass = [float(f) / float(m) for f, m in zip(mass_fractions, masses)]
    total = sum(per_mass)
    return tuple(p / total for p in per_mass)


def grain_mixture(dims: GrainDims, n_spheres: int, *, broken_fraction: float = 0.0,
                  broken_length_share: float = 0.5,
                  max_volume_error: float = MAX_VOLUME_ERROR) -> tuple[GrainTemplate, ...]:
    """The clump templates of a sample: one, or a mixture of size classes and broken grains.

    Without a spread (every sd None or 0) and without broken grains this is one template,
    ``mean``, of mass fraction 1.0: the clump of :func:`build_clump` for the mean ellipsoid.
    With a spread, the whole grains are the three :func:`size_classes`. Broken grains
    (:func:`broken_ellipsoid` of the mean grain) take ``broken_fraction`` of the mass and the
    whole grains share the rest by :func:`mass_weights` of their clump volumes. Every
    template has ``n_spheres`` spheres.

    Parameters
    ----------
    dims : GrainDims
        Mean dimensions and standard deviations, mm.
    n_spheres : int
        Spheres per clump, the same for every template.
    broken_fraction : float
        Mass fraction of broken grains, in :data:`BROKEN_FRACTION_RANGE`.
    broken_length_share : float
        Broken piece length / whole grain length, in :data:`BROKEN_SHARE_RANGE`.
    max_volume_error : float
        Bound on every clump's |volume error| (:func:`build_clump`).

    Returns
    -------
    tuple of GrainTemplate
        Size classes from small to large, then ``broken`` if any.

    Raises
    ------
    ConfigError
        Keyed by the GrainDims field or ``broken_fraction`` / ``broken_length_share``.
    InputError
        If a clump cannot be built within ``max_volume_error``.
    """
    lo, hi = BROKEN_FRACTION_RANGE
    if not lo <= broken_fraction <= hi:
        raise ConfigError("broken_fraction", f"must lie in [{lo:g}, {hi:g}] (mass fraction), got {broken_fraction!r}")
    lo, hi = BROKEN_SHARE_RANGE
    if not lo <= broken_length_share <= hi:
        raise ConfigError("broken_length_share", f"must lie in [{lo:g}, {hi:g}] (share of the grain length), "
                          f"got {broken_length_share!r}")
    mean = Ellipsoid.from_dims(dims)
    whole = size_classes(dims) if dims.has_spread else (("mean", mean, 1.0),)
    if len(whole) == 1 and broken_fraction == 0.0:
        return (GrainTemplate("mean", build_clump(mean, n_spheres, max_volume_error=max_volume_error), 1.0),)
    clumps = [build_clump(e, n_spheres, max_volume_error=max_volume_error) for _, e, _ in whole]
    shares = mass_weights([w for _, _, w in whole], [c.volume_mm3 for c in clumps])
    out = [GrainTemplate(name, c, (1.0 - broken_fraction) * s) for (name, _, _), c, s in zip(whole, clumps, shares)]
    if broken_fraction > 0.0:
        piece = build_clump(broken_ellipsoid(mean, broken_length_share), n_spheres, max_volume_error=max_volume_error)
        out.append(GrainTemplate("broken", piece, broken_fraction))
    return tuple(out)


#: Table 1 of the paper (means +- sd of 100 grains), mm.
PAPER_TABLE1 = {
    "HWR": GrainDims(6.83, 1.98, 1.70, 0.26, 0.10, 0.07, n_grains=100),
    "DWR": GrainDims(5.59, 2.61, 1.88, 0.20, 0.12, 0.10, n_grains=100),
}
