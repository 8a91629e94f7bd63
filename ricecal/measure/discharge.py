"""Discharge curves: the mass that has left the funnel against time since the gate opened.

One type, :class:`DischargeCurve`, for both sources: a run's ``discharge.txt`` (spheres left
in the funnel every check interval, written by the deck) and a recording's balance CSV
(``t_s,mass_g``, cumulative mass on the plate). :func:`discharge_metrics` reduces either to
the observables compared between simulation and experiment:

- ``discharge_start_s``: time from gate opening until 5 % of the final mass has left;
- ``discharge_rate_g_s``: mean mass flow rate, the least-squares slope of mass against
  time between 20 % and 80 % of the final mass (the steady part of a funnel discharge);
- ``discharge_end_s``: time until 95 % has left;
- ``discharge_intermittency``: share of the flowing time (5 %-95 %) in which the flow
  ran at less than a fifth of the mean rate (stalls, arching and re-starts; 0 for a steady
  stream);
- ``discharged_mass_g``: the mass on the balance once the flow has stopped (the median of the
  later records after the end, :func:`settled_mass_g`), g: less than the fill when the funnel hung up.

The 20-80 % rate mixes two regimes where the tube holds a large share of the fill: when the gate
opens, the grains standing in the tube fall out at several times the orifice's rate (the
*start-up*), then the funnel drains through the outlet at a steady rate set by the orifice (the
regime Beverloo's correlation describes). :func:`steady_phase` splits the two:

- ``discharge_startup_s``, ``discharge_startup_mass_g``, ``discharge_startup_rate_g_s``: where the
  start-up ends (s from the gate), the mass out by then (g) and its mean rate (g/s);
- ``discharge_steady_rate_g_s``: the rate fitted from there to 95 % of the mass (g/s), None where the
  flow has no steady phase (its rate changes by more than :data:`STEADY_CHANGE` between the two halves
  of that stretch, or the stretch carries less than :data:`STEADY_MIN_SHARE` of the mass: a tube
  emptying, not an orifice flowing);
- ``discharge_steady_share``: the share of the mass that stretch carries; ``discharge_steady_change``:
  the relative change of its rate between its halves.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ricecal.errors import InputError

log = logging.getLogger(__name__)

DISCHARGE_TXT = "discharge.txt"
#: Fractions of the final mass that bound the start, the steady window and the end.
START, STEADY, END = 0.05, (0.2, 0.8), 0.95
#: Share of the final mass out that marks the first outflow (:func:`aligned_at_first_outflow`).
FIRST = 0.01
#: How curves are aligned in time: at the gate's first movement, or at the first outflow.
ALIGNMENTS = ("gate", "first_outflow")
#: A check interval whose flow is below this share of the mean rate counts as stalled.
STALL_SHARE = 0.2
#: Gravitational acceleration, m/s^2.
G_M_S2 = 9.81
#: A stretch whose rate changes by more than this share between its halves is not steady.
STEADY_CHANGE = 0.25
#: A steady phase carries at least this share of the mass.
STEADY_MIN_SHARE = 0.25
#: What a balance weighs (a recording's ``balance.weighs``): everything that has left the funnel,
#: or what stays on the plate (a grain that rolls off the plate's edge is not weighed).
WEIGHS = ("outflow", "plate")
#: Fewest records in a steady phase (and its halves need three each to fit a rate).
STEADY_MIN_RECORDS = 6
STEADY_KEYS = ("discharge_startup_s", "discharge_startup_mass_g", "discharge_startup_rate_g_s",
               "discharge_steady_rate_g_s", "discharge_steady_share", "discharge_steady_change")
METRIC_KEYS = ("discharge_start_s", "discharge_rate_g_s", "discharge_end_s", "discharge_intermittency",
               "discharged_mass_g", *STEADY_KEYS)


@dataclass(frozen=True)
class DischargeCurve:
    """Cumulative discharged mass against time.

    Parameters
    ----------
    t_s : numpy.ndarray
        Time since the gate opened, s (increasing).
    mass_g : numpy.ndarray
        Mass that has left the funnel by then, g.
    source : str
        Where the curve came from (file name), for messages.
    """

    t_s: np.ndarray
    mass_g: np.ndarray
    source: str = ""

    def __post_init__(self) -> None:
        t, m = np.asarray(self.t_s, float), np.asarray(self.mass_g, float)
        if t.ndim != 1 or t.shape != m.shape or len(t) < 2:
            raise InputError(f"{self.source or 'discharge curve'}: needs two equal-length columns of >= 2 values")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(m))):
            raise InputError(f"{self.source or 'discharge curve'}: holds non-finite values")
        if np.any(np.diff(t) <= 0):
            raise InputError(f"{self.source or 'discharge curve'}: time must increase row by row")
        object.__setattr__(self, "t_s", t)
        object.__setattr__(self, "mass_g", m)

    def to_csv(self, path: Path) -> Path:
        """Write the curve as a recording's balance CSV (``t_s,mass_g``)."""
        rows = "\n".join(f"{t:.6f},{m:.6f}" for t, m in zip(self.t_s, self.mass_g))
        Path(path).write_text("t_s,mass_g\n" + rows + "\n")
        return Path(path)


def read_sim_discharge(path: Path, t_gate_s: float, n_spheres_total: int, spheres_per_grain: int,
                       grain_mass_g: float, weighs: str = "outflow") -> DischargeCurve:
    """The discharge curve of a run from the deck's ``discharge.txt``.

    Parameters
    ----------
    path : Path
        ``discharge.txt`` (columns ``t_s n_funnel_spheres n_spheres ke_per_grain_J``).
    t_gate_s : float
        Simulated time at which the gate started to open, s (``t_gate_s`` of the result).
    n_spheres_total : int
        Spheres inserted (grains x spheres per grain).
    spheres_per_grain : int
        Spheres of one clump.
    grain_mass_g : float
        Mass of one clump, g.
    weighs : {"outflow", "plate"}
        ``outflow``: the mass that has left the funnel (every sphere inserted and not in the funnel).
        ``plate``: the mass still in the simulation box and not in the funnel. The box's side walls
        stand at the plate's radius (``rig.plate_radius_mm``, or 10 mm beyond the funnel's top if
        that is wider), and a sphere that rolls past them leaves the run: it has fallen off the plate
        and a balance under the plate does not weigh it.
    """
    path = Path(path)
    if weighs not in WEIGHS:
        raise InputError(f"weighs must be one of {', '.join(WEIGHS)}, got {weighs!r}")
    try:
        data = np.loadtxt(path, skiprows=1, ndmin=2)
    except (OSError, ValueError) as err:
        raise InputError(f"{path}: cannot read the run's discharge record ({err})") from err
    if data.shape[1] < (3 if weighs == "plate" else 2):
        raise InputError(f"{path}: expected columns t_s n_funnel_spheres n_spheres ...")
    t, n_funnel = data[:, 0], data[:, 1]
    keep = t >= t_gate_s - 1e-12
    if keep.sum() < 2:
        raise InputError(f"{path}: fewer than two records after the gate opened at t = {t_gate_s:g} s")
    t, n_funnel = t[keep], n_funnel[keep]
    held = n_spheres_total if weighs == "outflow" else data[keep, 2]
    mass = np.clip(held - n_funnel, 0, None) / spheres_per_grain * grain_mass_g
    t = np.concatenate([[0.0], t - t_gate_s])
    mass = np.concatenate([[0.0], mass])
    _, idx = np.unique(t, return_index=True)
    return DischargeCurve(t[idx], mass[idx], str(path))


def fall_time_s(drop_mm: float) -> float:
    """Free-fall time from rest over ``drop_mm`` (mm) under gravity, s: sqrt(2 h / g)."""
    return math.sqrt(2.0 * max(float(drop_mm), 0.0) * 1e-3 / G_M_S2)


def arrival_curve(curve: DischargeCurve, drop_mm: float) -> DischargeCurve:
    """The mass a balance under the plate sees: the funnel's outflow delayed by the fall.

    Each grain leaving the outlet reaches the plate :func:`fall_time_s` (``drop_mm`` = the
    outlet height, mm) later; a grain landing on the pile falls a little less, which this
    ignores. The returned curve starts at t = 0 (gate opening) with zero mass.

    Parameters
    ----------
    curve : DischargeCurve
        Mass that has left the funnel against time since the gate opened (g, s).
    drop_mm : float
        Height of the outlet above the plate, mm.
    """
    t_fall = fall_time_s(drop_mm)
    t = np.concatenate([[0.0], curve.t_s + t_fall])
    m = np.concatenate([[0.0], curve.mass_g])
    return DischargeCurve(t, m, curve.source) if t_fall > 0 else curve


#: ``result.json`` fields :func:`run_discharge_curve` needs.
RUN_FIELDS = ("t_gate_s", "n_grains", "n_spheres_per_grain", "grain_mass_mg")


def run_discharge_curve(run_dir: Path, result: dict, weighs: str = "outflow") -> DischargeCurve | None:
    """A run's discharge curve from its ``discharge.txt`` and its result fields.

    Returns ``None`` when the run has no record or its result lacks one of
    :data:`RUN_FIELDS` (e.g. it failed before the gate opened). ``weighs`` is what the balance
    weighs (:data:`WEIGHS`, :func:`read_sim_discharge`).

    Raises
    ------
    InputError
        If the record is there but unreadable or too short.
    """
    path = Path(run_dir) / DISCHARGE_TXT
    if not path.is_file() or any(result.get(k) is None for k in RUN_FIELDS):
        return None
    nsph = int(result["n_spheres_per_grain"])
    return read_sim_discharge(path, float(result["t_gate_s"]), int(result["n_grains"]) * nsph, nsph,
                              float(result["grain_mass_mg"]) * 1e-3, weighs)


def until(curve: DischargeCurve, t_s: float) -> DischargeCurve:
    """The curve up to time ``t_s`` (s, on the curve's own clock): its records at or before it.

    Used to cut a run's outflow at the deck's first tap of a jammed funnel, so that it shows the
    hang-up an untapped funnel (a lab's) would have recorded.
    """
    keep = curve.t_s <= t_s + 1e-12
    if keep.sum() < 2:
        keep[:2] = True
    return DischargeCurve(curve.t_s[keep], curve.mass_g[keep], curve.source)


def aligned_at_first_outflow(curve: DischargeCurve, share: float = FIRST) -> DischargeCurve:
    """The curve with t = 0 where ``share`` of its final mass has left (the first outflow).

    When a recording does not say how its gate opened, start and end times counted from the
    gate differ between two rigs by the gates alone; counted from the first outflow, they
    describe the flow. Rate and intermittency do not change.

    Raises
    ------
    InputError
        If nothing was discharged.
    """
    m, total = _discharged(curve)
    return DischargeCurve(curve.t_s - _crossing(curve.t_s, m, share * total), curve.mass_g, curve.source)


def align(curve: DischargeCurve, how: str) -> DischargeCurve:
    """``curve`` aligned as ``how`` says (one of :data:`ALIGNMENTS`; ``gate``: unchanged)."""
    if how not in ALIGNMENTS:
        raise InputError(f"discharge alignment must be one of {', '.join(ALIGNMENTS)}, got {how!r}")
    return curve if how == "gate" else aligned_at_first_outflow(curve)


def curve_from_frame(df, source: str = "") -> DischargeCurve:
    """A curve from a recording's DataFrame (columns ``t_s``, ``mass_g``)."""
    return DischargeCurve(df["t_s"].to_numpy(float), df["mass_g"].to_numpy(float), source)


def _discharged(curve: DischargeCurve) -> tuple[np.ndarray, float]:
    """Mass out since the first record (running maximum: a balance's noise must not make mass flow
    back), g, and the total; raises :class:`InputError` if nothing was discharged."""
    m = np.maximum.accumulate(curve.mass_g)
    total = float(m[-1] - m[0])
    if not total > 0:
        raise InputError(f"{curve.source or 'discharge curve'}: no mass was discharged")
    return m - m[0], total


def _crossing(t: np.ndarray, m: np.ndarray, level: float) -> float:
    """First time the (running-maximum) mass reaches ``level``, linearly interpolated."""
    i = int(np.argmax(m >= level))
    if i == 0:
        return float(t[0])
    t0, t1, m0, m1 = t[i - 1], t[i], m[i - 1], m[i]
    return float(t0 + (level - m0) / (m1 - m0) * (t1 - t0)) if m1 > m0 else float(t1)


def discharge_metrics(curve: DischargeCurve) -> dict[str, float]:
    """Start, mean rate, end and intermittency of a discharge (definitions in the module docstring).

    Returns
    -------
    dict
        ``discharge_start_s`` (s), ``discharge_rate_g_s`` (g/s), ``discharge_end_s`` (s),
        ``discharge_intermittency`` (0..1), ``discharged_mass_g`` (g).

    Raises
    ------
    InputError
        If nothing was discharged or the steady window holds fewer than two records.
    """
    t = curve.t_s
    m, total = _discharged(curve)
    t_start, t_end = _crossing(t, m, START * total), _crossing(t, m, END * total)
    lo, hi = STEADY[0] * total, STEADY[1] * total
    sel = (m >= lo) & (m <= hi)
    if sel.sum() < 2:  # a coarse record: take the two records around the window
        i0 = max(0, int(np.argmax(m >= lo)) - 1)
        i1 = min(len(m) - 1, int(np.argmax(m >= hi)))
        sel = np.zeros(len(m), bool)
        sel[i0:i1 + 1] = True
    if sel.sum() < 2:
        raise InputError(f"{curve.source or 'discharge curve'}: too few records to fit the discharge rate")
    rate = float(np.polyfit(t[sel], m[sel], 1)[0])
    dt, dm = np.diff(t), np.diff(m)
    mid = 0.5 * (t[1:] + t[:-1])
    flowing = (mid >= t_start) & (mid <= t_end)
    stalled = flowing & (dm / dt < STALL_SHARE * rate)
    inter = float(dt[stalled].sum() / dt[flowing].sum()) if dt[flowing].sum() > 0 else 0.0
    return {"discharge_start_s": t_start, "discharge_rate_g_s": rate, "discharge_end_s": t_end,
            "discharge_intermittency": inter, "discharged_mass_g": settled_mass_g(curve, t_end, total),
            **steady_phase(curve).fields()}


@dataclass(frozen=True)
class SteadyPhase:
    """A discharge split into its start-up and its steady phase (:func:`steady_phase`).

    Attributes
    ----------
    startup_s : float
        Time from the gate at which the start-up ends and the steady stretch begins, s.
    startup_mass_g : float
        Mass out by then, g.
    startup_rate_g_s : float
        Mean rate of the start-up (from the first outflow), g/s.
    rate_g_s : float
        Rate fitted over the stretch from ``startup_s`` to 95 % of the mass, g/s.
    share : float
        Share of the mass that stretch carries.
    change : float
        Relative change of its rate between its second and first half (signed).
    steady : bool
        True if the stretch is a steady flow (:data:`STEADY_CHANGE`, :data:`STEADY_MIN_SHARE`).
    """

    startup_s: float
    startup_mass_g: float
    startup_rate_g_s: float
    rate_g_s: float
    share: float
    change: float
    steady: bool

    def fields(self) -> dict[str, float | None]:
        """The result keys (:data:`STEADY_KEYS`); the steady rate None where the flow has no steady
        phase, and any value that could not be measured None."""
        def num(v: float) -> float | None:
            return float(v) if math.isfinite(v) else None

        return {"discharge_startup_s": num(self.startup_s), "discharge_startup_mass_g": num(self.startup_mass_g),
                "discharge_startup_rate_g_s": num(self.startup_rate_g_s),
                "discharge_steady_rate_g_s": num(self.rate_g_s) if self.steady else None,
                "discharge_steady_share": num(self.share), "discharge_steady_change": num(self.change)}


def _slope(t: np.ndarray, m: np.ndarray) -> float:
    return float(np.polyfit(t, m, 1)[0]) if len(t) >= 2 and np.ptp(t) > 0 else math.nan


def steady_phase(curve: DischargeCurve) -> SteadyPhase:
    """Split a discharge into its start-up and its steady phase.

    Between the first outflow (:data:`FIRST` of the mass) and :data:`END` of it, the mass is fitted
    by two straight lines joined at a break (least squares over every record as the break): the
    first is the start-up (the tube's grains falling out), the second the flow through the outlet.
    The fit runs on the flowing time: intervals in which the flow stalled (below
    :data:`STALL_SHARE` of the mean rate: an arch over the outlet, counted by
    ``discharge_intermittency``) are taken out first, so the steady rate is the outlet's rate while
    it flows and a stall is not mistaken for the end of a start-up.
    That second stretch is steady if it carries at least :data:`STEADY_MIN_SHARE` of the mass and
    its rate, fitted on each half, changes by at most :data:`STEADY_CHANGE`.

    A 40 g run of the paper's rig: about 7 g leave in the first 0.12-0.14 s at about 70 g/s, then
    the rest flows at 16-20 g/s, steady to within 17 %.

    >>> t = np.arange(0.0, 2.2, 0.02)
    >>> m = np.cumsum(np.where(t < 0.2, 35.0, np.where(t < 1.8, 19.0, 0.0)) * 0.02)
    >>> sp = steady_phase(DischargeCurve(t, m))
    >>> round(sp.rate_g_s, 1), sp.steady, round(sp.startup_s, 2)
    (19.0, True, 0.18)
    >>> tube = DischargeCurve(t[:40], 6.0 * (1.0 - np.exp(-t[:40] / 0.15)))  # a tube emptying
    >>> steady_phase(tube).steady
    False

    Raises
    ------
    InputError
        If nothing was discharged.
    """
    t = curve.t_s
    m, total = _discharged(curve)
    t0, t1 = _crossing(t, m, FIRST * total), _crossing(t, m, END * total)
    sel = (t >= t0 - 1e-12) & (t <= t1 + 1e-12)
    tt = np.concatenate([[t0], t[sel & (t > t0) & (t < t1)], [t1]])
    mm = np.interp(tt, t, m)
    n = len(tt)
    dt, dm = np.diff(tt), np.diff(mm)
    mean_rate = (mm[-1] - mm[0]) / (tt[-1] - tt[0]) if tt[-1] > tt[0] else 0.0
    flowing = dm >= STALL_SHARE * mean_rate * dt
    tt = tt[0] + np.concatenate([[0.0], np.cumsum(np.where(flowing, dt, 0.0))])  # flowing time, s
    t_of = np.concatenate([[t0], t0 + np.cumsum(dt)])  # each record's own time, s
    best = None
    for i in range(1, n - 1):
        x = np.column_stack([np.ones(n), tt, np.maximum(0.0, tt - tt[i])])
        coef, *_ = np.linalg.lstsq(x, mm, rcond=None)
        sse = float(((x @ coef - mm) ** 2).sum())
        if best is None or sse < best[0] - 1e-15:
            best = (sse, i)
    i = best[1] if best is not None else 0
    ts, ms = tt[i:], mm[i:]
    rate = _slope(ts, ms)
    half = 0.5 * (ts[0] + ts[-1])
    first, second = ts <= half, ts >= half
    enough = len(ts) >= STEADY_MIN_RECORDS and first.sum() >= 3 and second.sum() >= 3
    change = (_slope(ts[second], ms[second]) - _slope(ts[first], ms[first])) / rate \
        if enough and rate > 0 else math.nan
    share = float((ms[-1] - ms[0]) / total)
    startup_rate = float((mm[i] - mm[0]) / (tt[i] - tt[0])) if tt[i] > tt[0] else math.nan
    steady = bool(enough and rate > 0 and abs(change) <= STEADY_CHANGE and share >= STEADY_MIN_SHARE)
    return SteadyPhase(float(t_of[i]), float(mm[i]), startup_rate, rate, share, float(change), steady)


#: Records after the discharge end from which the settled mass is their median (fewer: the total).
SETTLED_RECORDS = 6


def settled_mass_g(curve: DischargeCurve, t_end_s: float, total_g: float) -> float:
    """The mass on the balance once the flow has stopped, g, less the first record: the median of
    the later half of the records from the discharge end (``t_end_s``, s) on (a balance's noise does
    not raise it, as it raises a running maximum); ``total_g``, the running maximum's total
    (:func:`discharge_metrics`), when the record stops with the flow (fewer than
    :data:`SETTLED_RECORDS` records after the end). Less than the fill when the funnel hung up."""
    tail = curve.mass_g[curve.t_s >= t_end_s - 1e-12]
    if len(tail) < SETTLED_RECORDS:
        return float(total_g)
    return float(np.median(tail[len(tail) // 2:]) - curve.mass_g[0])
