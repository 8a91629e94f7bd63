"""Experimental designs for the DEM calibration of white rice.

One pure function per design family, each returning a :class:`pandas.DataFrame`
with one row per run. Column naming scheme (the same in every design and in
:mod:`ricecal.calibrate.analysis`):

* ``X1`` ... ``X9`` (the factor's *symbol*): the **coded** level (-1 = low, +1 = high,
  0 = centre, fractional or beyond ±1 for axial or path points);
* ``poisson_ratio`` ... ``rolling_rs`` (the factor's *key*): the **natural** value in the
  factor's unit, ``key = centre + coded * half_range``;
* bookkeeping columns first: ``run`` (1-based, standard order), ``point_type`` (CCD),
  ``step`` (steepest ascent), ``replicate`` and ``seed`` (verification).

The paper's factors are in :data:`PAPER_FACTORS` (Table 3). Designs:

* :func:`plackett_burman` -- pyDOE3 ``pbdesign`` or the cyclic generator of the paper's
  Table 4 (:func:`paper_pb20`);
* :func:`steepest_ascent`, :func:`steepest_path_from_effects` -- Table 6;
* :func:`central_composite` -- pyDOE3 ``ccdesign`` or a custom axial distance
  (:func:`paper_ccd` lays out Table 8);
* :func:`verification_design` -- replicated runs at one point.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
import pyDOE3

from ricecal.errors import InputError

logger = logging.getLogger(__name__)

__all__ = [
    "Factor", "PAPER_FACTORS", "PAPER_CCD_LEVELS", "as_factors", "factor_table",
    "plackett_burman", "paper_pb20", "design_frame", "path_value", "steepest_ascent", "steepest_path_from_effects",
    "central_composite", "paper_ccd", "verification_design",
]


@dataclass(frozen=True)
class Factor:
    """One design factor.

    Parameters
    ----------
    symbol : str
        Coded-column name, e.g. ``"X5"``.
    key : str
        Natural-column name (the ricecal parameter key), e.g. ``"friction_rr"``.
    unit : str
        Unit of the natural value (``""`` if dimensionless, as in :mod:`ricecal.model.factors`).
    low, high : float
        Natural values at coded -1 and +1.
    description : str
        Plain-language name.
    """

    symbol: str
    key: str
    unit: str
    low: float
    high: float
    description: str = ""

    def __post_init__(self) -> None:
        for name in ("symbol", "key"):
            value = getattr(self, name)
            if not isinstance(value, str) or not value.isidentifier():
                raise InputError(f"factor {name} {value!r} must be a Python identifier")
        lo, hi = float(self.low), float(self.high)
        if not (np.isfinite(lo) and np.isfinite(hi)) or not lo < hi:
            raise InputError(f"factor {self.key}: need finite low < high, got {self.low}, {self.high}")
        object.__setattr__(self, "low", lo)
        object.__setattr__(self, "high", hi)

    @property
    def center(self) -> float:
        """Natural value at coded 0."""
        return (self.low + self.high) / 2.0

    @property
    def half_range(self) -> float:
        """Natural distance of one coded unit."""
        return (self.high - self.low) / 2.0

    def to_natural(self, coded):
        """Natural value(s) of coded level(s), rounded to 12 decimals."""
        return np.round(self.center + np.asarray(coded, dtype=float) * self.half_range, 12)

    def to_coded(self, natural):
        """Coded level(s) of natural value(s)."""
        return (np.asarray(natural, dtype=float) - self.center) / self.half_range

    def with_levels(self, low: float, high: float) -> "Factor":
        """The same factor with other natural low/high levels."""
        return Factor(self.symbol, self.key, self.unit, low, high, self.description)


#: Table 3 of the paper: the nine DEM parameters and their PB levels (rr = rice-rice,
#: rs = rice-stainless steel). The text gives 0.01-0.15 for X9; Table 3 (used) has 0.1.
PAPER_FACTORS: tuple[Factor, ...] = (
    Factor("X1", "poisson_ratio", "", 0.2, 0.3, "Poisson's ratio of white rice"),
    Factor("X2", "density_kg_m3", "kg/m^3", 1350, 1550, "Density of white rice"),
    Factor("X3", "shear_modulus_mpa", "MPa", 1, 3.75, "Shear modulus of white rice"),
    Factor("X4", "restitution_rr", "", 0.25, 0.55, "Particle-particle restitution coefficient"),
    Factor("X5", "friction_rr", "", 0.45, 0.95, "Particle-particle static friction coefficient"),
    Factor("X6", "rolling_rr", "", 0.001, 0.15, "Particle-particle rolling friction coefficient"),
    Factor("X7", "restitution_rs", "", 0.3, 0.6, "Particle-stainless steel restitution coefficient"),
    Factor("X8", "friction_rs", "", 0.35, 0.55, "Particle-stainless steel static friction coefficient"),
    Factor("X9", "rolling_rs", "", 0.01, 0.1, "Particle-stainless steel rolling friction coefficient"),
)

#: Table 7 of the paper: CCD levels (natural values at coded -1/+1) per rice variety, =
#: steepest-ascent steps 1/3 (HWR) and 2/4 (DWR) of Table 6. The Conclusions' HWR
#: rolling range "0 to 0.015" contradicts Table 7 and Table 6 (0 to 0.03).
PAPER_CCD_LEVELS: dict[str, dict[str, tuple[float, float]]] = {
    "HWR": {"friction_rr": (0.45, 0.55), "rolling_rr": (0.0, 0.03)},
    "DWR": {"friction_rr": (0.5, 0.6), "rolling_rr": (0.015, 0.045)},
}

_BY_NAME = {f.key: f for f in PAPER_FACTORS} | {f.symbol: f for f in PAPER_FACTORS}

# Plackett & Burman (1946) cyclic generators (first column; later columns are the
# generator shifted down by one row each; a final row of all -1 is appended).
_CYCLIC_GENERATORS = {
    4: "++-",
    8: "+++-+--",
    12: "++-+++---+-",
    20: "++--++++-+-+----++-",
    24: "+++++-+-++--++--+-+----",
}


def as_factors(spec=None) -> tuple[Factor, ...]:
    """Normalise a factor specification.

    Parameters
    ----------
    spec : None, sequence or mapping
        ``None`` -> :data:`PAPER_FACTORS`; a sequence of :class:`Factor` or of paper
        keys/symbols (``"friction_rr"`` or ``"X5"``); or a mapping name -> ``(low, high)``
        or -> :class:`Factor`. A paper key/symbol keeps its paper symbol, key and unit
        with the given levels; any other name becomes the key, with the next free
        symbol from ``X10`` on (never a paper symbol), or give a :class:`Factor`.

    Returns
    -------
    tuple of Factor
    """
    if spec is None:
        return PAPER_FACTORS
    if isinstance(spec, Factor):
        spec = [spec]
    items = list(spec.items()) if isinstance(spec, Mapping) else [(s, None) for s in spec]
    if not items:
        raise InputError("factors: at least one factor is needed")
    out, extra = [], 10
    for name, value in items:
        if isinstance(name, Factor):
            out.append(name)
            continue
        if isinstance(value, Factor):
            out.append(value)
            continue
        base = _BY_NAME.get(name)
        if value is None:
            if base is None:
                raise InputError(f"factors: unknown factor {name!r}; give (low, high) or a Factor; "
                                 f"known: {', '.join(f.key for f in PAPER_FACTORS)}")
            out.append(base)
            continue
        try:
            low, high = (float(v) for v in value)
        except (TypeError, ValueError):
            raise InputError(f"factors: {name}: expected (low, high), got {value!r}") from None
        if base is not None:
            out.append(base.with_levels(low, high))
        else:
            out.append(Factor(f"X{extra}", str(name), "", low, high, str(name)))
            extra += 1
    for attr in ("symbol", "key"):
        names = [getattr(f, attr) for f in out]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise InputError(f"factors: duplicate {attr} {', '.join(dup)}")
    return tuple(out)


def factor_table(factors=None) -> pd.DataFrame:
    """The factors as a table (symbol, key, unit, low, high, center, description)."""
    fs = as_factors(factors)
    return pd.DataFrame([{"symbol": f.symbol, "key": f.key, "unit": f.unit, "low": f.low,
                          "high": f.high, "center": f.center, "description": f.description}
                         for f in fs])


def design_frame(coded: np.ndarray, factors: Sequence[Factor], front: dict | None = None) -> pd.DataFrame:
    """A design table from coded rows: ``run`` (1-based), the ``front`` columns, then each
    factor's coded column (its symbol) and natural column (its key)."""
    coded = np.asarray(coded, dtype=float).reshape(-1, len(factors))
    coded = np.round(coded, 12) + 0.0  # clean -0.0 and float noise
    data = {"run": np.arange(1, coded.shape[0] + 1)}
    data.update(front or {})
    for j, f in enumerate(factors):
        data[f.symbol] = coded[:, j]
    for j, f in enumerate(factors):
        data[f.key] = f.to_natural(coded[:, j]) + 0.0
        if f.low >= 0 and (data[f.key] < 0).any():
            logger.warning("design puts %s below zero (min %g): not physical for a "
                           "non-negative parameter", f.key, data[f.key].min())
    return pd.DataFrame(data)


def _cyclic_pb(n_runs: int, k: int) -> np.ndarray:
    gen = np.array([1.0 if c == "+" else -1.0 for c in _CYCLIC_GENERATORS[n_runs]])
    m = n_runs - 1
    rows = np.array([[gen[(i - j) % m] for j in range(k)] for i in range(m)])
    return np.vstack([rows, -np.ones((1, k))])


def plackett_burman(factors=None, n_runs: int | None = None, generator: str = "pyDOE3") -> pd.DataFrame:
    """Plackett-Burman screening design (two levels, main effects).

    Parameters
    ----------
    factors : factor spec, optional
        See :func:`as_factors`; default :data:`PAPER_FACTORS`.
    n_runs : int, optional
        Number of runs, a multiple of 4 greater than the number of factors. Default:
        pyDOE3's choice (the next multiple of 4 above the factor count, 12 for 9
        factors) or, for ``generator="cyclic"``, the smallest cyclic size that fits.
    generator : {"pyDOE3", "cyclic", "paper"}
        ``"pyDOE3"``: ``pyDOE3.pbdesign(n_runs - 1)`` (its Hadamard/Paley construction,
        rows in pyDOE3's order, last row all +1) truncated to the first factor columns;
        supports 4, 8, 12, 16, 20, 24, 32, 40, 48, ... runs. ``"cyclic"`` (alias ``"paper"``):
        the Plackett & Burman (1946) cyclic construction used by Minitab and by the paper's
        Table 4 -- column 1 is the generator, column j+1 is column j shifted down one row
        (row i, column j = g[(i - j) mod (N-1)]), plus a final row of all -1; sizes
        4, 8, 12, 20, 24.

    Returns
    -------
    pandas.DataFrame
        ``run``, coded symbol columns (±1), natural key columns.
    """
    fs = as_factors(factors)
    k = len(fs)
    gen = generator.lower()
    if gen in ("cyclic", "paper", "minitab"):
        sizes = sorted(_CYCLIC_GENERATORS)
        if n_runs is None:
            fit = [n for n in sizes if n > k]
            if not fit:
                raise InputError(f"plackett_burman: no cyclic generator for {k} factors (max 23)")
            n_runs = fit[0]
        if n_runs not in _CYCLIC_GENERATORS or n_runs <= k:
            raise InputError(f"plackett_burman: n_runs={n_runs}: cyclic generators exist for "
                             f"{sizes} runs and need n_runs > {k} factors")
        coded = _cyclic_pb(n_runs, k)
    elif gen == "pydoe3":
        if n_runs is None:
            coded = pyDOE3.pbdesign(k)
        else:
            if int(n_runs) != n_runs or n_runs % 4 or n_runs <= k:
                raise InputError(f"plackett_burman: n_runs={n_runs} must be a multiple of 4 "
                                 f"greater than the {k} factors")
            try:
                coded = pyDOE3.pbdesign(int(n_runs) - 1)[:, :k]
            except AssertionError:
                raise InputError(f"plackett_burman: pyDOE3 has no {n_runs}-run design (it builds "
                                 "2^e, 12*2^e and 20*2^e runs)") from None
    else:
        raise InputError(f"plackett_burman: generator {generator!r} must be 'pyDOE3' or 'cyclic'")
    logger.info("Plackett-Burman design: %d runs, %d factors (%s)", coded.shape[0], k, gen)
    return design_frame(coded, fs)


def paper_pb20() -> pd.DataFrame:
    """The paper's 20-run PB design of Table 4, row for row (cyclic PB-20, 9 factors)."""
    return plackett_burman(PAPER_FACTORS, n_runs=20, generator="cyclic")


def _named(values: Mapping, fs: Sequence[Factor], what: str) -> dict[str, float]:
    by = {f.key: f for f in fs} | {f.symbol: f for f in fs}
    out = {}
    for name, v in dict(values).items():
        if name not in by:
            raise InputError(f"{what}: unknown factor {name!r}; known: {', '.join(f.key for f in fs)}")
        try:
            out[by[name].key] = float(v)
        except (TypeError, ValueError):
            raise InputError(f"{what}: {name}: {v!r} is not a number") from None
    return out


def path_value(start: float, step: float, i):
    """Natural value at 1-based path step(s) ``i`` of a path from ``start`` by equal steps of ``step``
    (rounded to 12 decimals, so that steps of 0.05 land on 0.45, 0.5, ... exactly)."""
    return np.round(start + (np.asarray(i) - 1) * step, 12)


def steepest_ascent(start: Mapping, step: Mapping, n_steps: int, factors=None,
                    base: Mapping | None = None) -> pd.DataFrame:
    """Steepest-ascent path: equal natural steps from a start point.

    Parameters
    ----------
    start : mapping
        Natural start values of the moving factors (key or symbol -> value).
    step : mapping
        Natural step of each moving factor; keys must equal those of ``start``.
    n_steps : int
        Number of path points (rows), the first being ``start``. Table 6 has 6.
    factors : factor spec, optional
        All factors of the run (default :data:`PAPER_FACTORS`); coded columns are
        relative to their low/high levels.
    base : mapping, optional
        Natural values of held factors; others are held at their centre (the means of
        Table 3, as in the paper).

    Returns
    -------
    pandas.DataFrame
        ``run``, ``step`` (1-based), coded columns, natural columns.
    """
    fs = as_factors(factors)
    s0, ds = _named(start, fs, "start"), _named(step, fs, "step")
    if set(s0) != set(ds):
        raise InputError(f"steepest_ascent: start and step name different factors: {sorted(s0)} vs {sorted(ds)}")
    if int(n_steps) != n_steps or n_steps < 1:
        raise InputError(f"steepest_ascent: n_steps={n_steps} must be a positive integer")
    held = _named(base or {}, fs, "base")
    i = np.arange(1, int(n_steps) + 1)
    coded = np.empty((len(i), len(fs)))
    for j, f in enumerate(fs):
        nat = path_value(s0[f.key], ds[f.key], i) if f.key in s0 else np.full(len(i), held.get(f.key, f.center))
        coded[:, j] = f.to_coded(nat)
    return design_frame(coded, fs, {"step": i})


def steepest_path_from_effects(effects, n_steps: int, base_factor: str | None = None,
                               base_step: float | None = None, start: Mapping | None = None,
                               factors=None, sense: str = "ascent") -> pd.DataFrame:
    """Steepest-ascent (or -descent) path derived from screening effects (standard RSM).

    With coded coefficients ``b_i = effect_i / 2``, the base factor ``j`` (largest
    ``|b|`` unless given) moves ``dx_j`` coded units per step and every other factor
    ``dx_i = b_i / |b_j| * dx_j`` (sign from ``sense``); natural steps are
    ``du_i = dx_i * half_range_i``, i.e. proportional to effect x half-range.

    Parameters
    ----------
    effects : mapping, pandas.Series or PBResult
        Main effects (key or symbol -> effect) of the factors that move; a
        :class:`ricecal.calibrate.analysis.PBResult` uses its significant (p < 0.05) factors.
    n_steps : int
        Number of path points including the start.
    base_factor : str, optional
        Key or symbol of the base factor.
    base_step : float, optional
        Natural step size of the base factor (its sign is ignored); default one tenth
        of its low-high range (0.2 coded units).
    start : mapping, optional
        Natural start values; default the centre of each moving factor.
    factors : factor spec, optional
        Default :data:`PAPER_FACTORS`.
    sense : {"ascent", "descent"}
        Move up or down the fitted gradient.

    Returns
    -------
    pandas.DataFrame
        As :func:`steepest_ascent`; ``df.attrs["step"]`` holds the natural steps and
        ``df.attrs["base_factor"]`` the base factor key.

    Notes
    -----
    From the paper's HWR effects (X5 4.946, X6 14.516) and an X6 step of 0.015 this gives
    an X5 step of 0.0171, not the 0.05 of Table 6: the paper's path is not the steepest
    one of its own PB effects.
    """
    fs = as_factors(factors)
    if hasattr(effects, "table"):
        t = effects.table
        effects = t.loc[t["p"] < 0.05, "effect"].to_dict()
    eff = _named(effects, fs, "effects")
    if not eff:
        raise InputError("steepest_path_from_effects: no effects given")
    by = {f.key: f for f in fs}
    b = {k: v / 2.0 for k, v in eff.items()}
    if base_factor is None:
        base_key = max(b, key=lambda k: abs(b[k]))
    else:
        base_key = next((f.key for f in fs if base_factor in (f.key, f.symbol)), None)
        if base_key not in b:
            raise InputError(f"steepest_path_from_effects: base_factor {base_factor!r} has no effect")
    if b[base_key] == 0:
        raise InputError("steepest_path_from_effects: the base factor's effect is zero")
    if sense not in ("ascent", "descent"):
        raise InputError(f"steepest_path_from_effects: sense {sense!r} must be 'ascent' or 'descent'")
    fb = by[base_key]
    dx_base = abs(base_step) / fb.half_range if base_step is not None else 0.2
    sign = 1.0 if sense == "ascent" else -1.0
    step = {k: sign * b[k] / abs(b[base_key]) * dx_base * by[k].half_range for k in b}
    s0 = _named(start, fs, "start") if start is not None else {k: by[k].center for k in b}
    if set(s0) != set(step):
        raise InputError("steepest_path_from_effects: start must name the factors with effects")
    df = steepest_ascent(s0, step, n_steps, fs)
    df.attrs.update(step=step, base_factor=base_key)
    return df


def _alpha_value(k: int, alpha, face: str, center: tuple[int, int]) -> float:
    if isinstance(alpha, str):
        a = alpha.lower()
        if a not in ("orthogonal", "o", "rotatable", "r"):
            raise InputError(f"central_composite: alpha {alpha!r} must be 'orthogonal', 'rotatable' or a number")
        if face in ("faced", "ccf"):
            return 1.0
        H = pyDOE3.ccdesign(k, center=center, alpha=a, face="ccc")
        return float(np.abs(H).max())
    try:
        value = float(alpha)
    except (TypeError, ValueError):
        raise InputError(f"central_composite: alpha {alpha!r} is not a number") from None
    if not np.isfinite(value) or value <= 0:
        raise InputError(f"central_composite: alpha={alpha} must be positive")
    if face in ("faced", "ccf") and value != 1.0:
        raise InputError("central_composite: a faced design has alpha = 1")
    return value


def central_composite(factors_lowhigh, alpha="orthogonal", face: str = "circumscribed",
                      center=(4, 4), order: str = "standard") -> pd.DataFrame:
    """Central composite design: 2^k factorial + 2k axial + centre points.

    Parameters
    ----------
    factors_lowhigh : factor spec
        Factors and the natural values at coded -1/+1 (see :func:`as_factors`), e.g.
        ``{"friction_rr": (0.45, 0.55), "rolling_rr": (0, 0.03)}``; at least two.
    alpha : {"orthogonal", "rotatable"} or float
        Axial distance. Strings are pyDOE3's rules (``ccdesign``; "orthogonal" depends
        on the centre split). A number is used as given, e.g. ``0.5`` for Table 8
        (axial points inside the factorial square).
    face : {"circumscribed", "ccc", "inscribed", "cci", "faced", "ccf"}
        pyDOE3's semantics: circumscribed = factorial ±1, axial ±alpha; inscribed =
        factorial ±1/alpha, axial ±1; faced = axial ±1.
    center : int or (int, int)
        Centre points; a pair is pyDOE3's (factorial block, axial block). An int ``c``
        is taken as ``(c, 0)``.
    order : {"standard", "pyDOE3"}
        "standard" is Minitab's (and Table 8's) order: factorial in Yates order (first
        factor fastest), axial (-a, +a) factor by factor, then all centre points.
        "pyDOE3" is ``ccdesign``'s: factorial (last factor fastest), centre block 1,
        axial, centre block 2.

    Returns
    -------
    pandas.DataFrame
        ``run``, ``point_type`` (factorial/axial/center), coded, natural;
        ``df.attrs["alpha"]`` is the axial distance of the circumscribed form.
    """
    fs = as_factors(factors_lowhigh)
    k = len(fs)
    if k < 2:
        raise InputError("central_composite: needs at least two factors")
    face = face.lower()
    if face not in ("circumscribed", "ccc", "inscribed", "cci", "faced", "ccf"):
        raise InputError(f"central_composite: face {face!r} is not circumscribed/inscribed/faced")
    cen = (int(center), 0) if np.ndim(center) == 0 else tuple(int(c) for c in center)
    if len(cen) != 2 or min(cen) < 0:
        raise InputError(f"central_composite: center={center!r} must be an int or a pair of ints >= 0")
    a = _alpha_value(k, alpha, face, cen)
    fac_scale, ax = (1.0 / a, 1.0) if face in ("inscribed", "cci") else (1.0, a)
    if order == "standard":
        fact = np.array([[1.0 if (r >> j) & 1 else -1.0 for j in range(k)] for r in range(2 ** k)])
        blocks = [fact * fac_scale, pyDOE3.doe_star.star(k)[0] * ax, np.zeros((sum(cen), k))]
    elif order == "pyDOE3":
        blocks = [pyDOE3.ff2n(k) * fac_scale, np.zeros((cen[0], k)),
                  pyDOE3.doe_star.star(k)[0] * ax, np.zeros((cen[1], k))]
    else:
        raise InputError(f"central_composite: order {order!r} must be 'standard' or 'pyDOE3'")
    coded = np.vstack(blocks)
    nz = (np.abs(coded) > 1e-12).sum(axis=1)
    ptype = np.where(nz == 0, "center", np.where(nz == 1, "axial", "factorial"))
    df = design_frame(coded, fs, {"point_type": ptype})
    df.attrs["alpha"] = a
    logger.info("CCD: %d factors, alpha=%.4g, face=%s, %d runs", k, a, face, len(df))
    return df


def paper_ccd(variety: str = "HWR") -> pd.DataFrame:
    """Table 8's 13-run layout with Table 7's levels for ``variety`` ("HWR" or "DWR").

    Factorial ±1, axial ±0.5 (coded), 5 centre points, in the paper's run order.
    """
    if variety not in PAPER_CCD_LEVELS:
        raise InputError(f"paper_ccd: variety {variety!r} must be one of {sorted(PAPER_CCD_LEVELS)}")
    return central_composite(PAPER_CCD_LEVELS[variety], alpha=0.5, center=5)


def _is_prime(n: int) -> bool:
    if n < 2:
        return False
    return all(n % d for d in range(2, int(n ** 0.5) + 1))


def verification_design(point: Mapping, n_replicates: int = 3, seeds: Sequence[int] | None = None,
                        factors=None) -> pd.DataFrame:
    """Replicated runs at one parameter point (the paper's verification: 3 per variety).

    Parameters
    ----------
    point : mapping
        Natural values (key or symbol -> value), e.g. ``{"friction_rr": 0.5,
        "rolling_rr": 0.0146}``; unnamed factors are held at their centre (Table 3 means).
    n_replicates : int
        Number of runs.
    seeds : sequence of int, optional
        One random seed per run; LIGGGHTS needs primes > 10000. Default: the first
        ``n_replicates`` primes above 10000 (10007, 10009, 10037, ...).
    factors : factor spec, optional
        Default :data:`PAPER_FACTORS`.

    Returns
    -------
    pandas.DataFrame
        ``run``, ``replicate``, ``seed``, coded, natural.
    """
    fs = as_factors(factors)
    if int(n_replicates) != n_replicates or n_replicates < 1:
        raise InputError(f"verification_design: n_replicates={n_replicates} must be a positive integer")
    n = int(n_replicates)
    if seeds is None:
        seeds, c = [], 10001
        while len(seeds) < n:
            if _is_prime(c):
                seeds.append(c)
            c += 2
    seeds = list(seeds)
    if len(seeds) != n:
        raise InputError(f"verification_design: {len(seeds)} seeds given for {n} replicates")
    for s in seeds:
        if isinstance(s, bool) or int(s) != s or not _is_prime(int(s)) or s <= 10000:
            raise InputError(f"verification_design: seed {s!r} must be a prime > 10000 (LIGGGHTS)")
    if len(set(seeds)) != n:
        raise InputError("verification_design: seeds must differ between replicates")
    p = _named(point, fs, "point")
    row = [f.to_coded(p.get(f.key, f.center)) for f in fs]
    coded = np.tile(np.array(row, dtype=float), (n, 1))
    return design_frame(coded, fs, {"replicate": np.arange(1, n + 1), "seed": [int(s) for s in seeds]})


def latin_hypercube(factors_lowhigh, n_runs: int, seed: int = 0) -> pd.DataFrame:
    """Space-filling start of a sequential design: a Latin hypercube in the coded box.

    scipy's ``qmc.LatinHypercube`` with centred strata (each factor's n levels are the
    stratum centres) and the centred-discrepancy optimisation, so the design is the same
    for the same ``seed`` on every machine.

    Parameters
    ----------
    factors_lowhigh : factor spec
        Factors and natural values at coded -1/+1 (see :func:`as_factors`).
    n_runs : int
        Number of points (>= 2).
    seed : int
        Seed of the random permutation.

    Returns
    -------
    pandas.DataFrame
        ``run``, coded columns (symbols) and natural columns (keys).
    """
    from scipy.stats import qmc

    fs = as_factors(factors_lowhigh)
    if int(n_runs) != n_runs or n_runs < 2:
        raise InputError(f"latin_hypercube: n_runs={n_runs} must be an integer >= 2")
    u = qmc.LatinHypercube(d=len(fs), scramble=False, optimization="random-cd", seed=seed).random(int(n_runs))
    return design_frame(2.0 * u - 1.0, fs)
