"""The base calibration of ``ricecal diagnose``: the recording's design, its simulated points, the
calibrated base model (stage 1 of :mod:`ricecal.diagnose.diagnosis`).

:func:`design_for_recording` gives the design the recording's rig, fill, grain, gate and kernel
mass; :class:`Simulator` runs designs through the normal runner and measures their piles as the
recording's camera would; :func:`calibrate` fits the ``diagnose.factors`` to the recorded
responses over a 2^k factorial plus centre, widens the box where the point lands on its edge
(:func:`widen`), and simulates the calibrated point: a :class:`Calibrated` that every later stage
compares with.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from ricecal.diagnose.attribution import (LinearModel, calibration_points, fit_linear, item_table, pooled_sd,
                                          residuals, solve_calibration)
from ricecal.diagnose.instrument import instrument_sd
from ricecal.diagnose.spec import DIAG_KEYS, PROFILE, DiagnoseSpec
from ricecal.errors import RicecalError, RunError
from ricecal.measure.recording import Recording
from ricecal.model.design import Design, SampleSpec
from ricecal.model.factors import FACTOR_BY_KEY, Factors
from ricecal.sim.statepoint import smaller_step

log = logging.getLogger(__name__)


#: Default camera scale for simulated piles when the recording does not give one, mm/px.
DEFAULT_MM_PER_PX = 0.125


# ---------------------------------------------------------------- simulations
@dataclass(frozen=True)
class Point:
    """One simulated setting and what its seeds gave."""

    label: str
    design: Design
    table: pd.DataFrame | None
    n_ok: int
    statuses: tuple[str, ...]
    run_dirs: tuple[Path, ...]
    error: str = ""


class Simulator:
    """Runs designs through the normal runner and measures their piles like the recording."""

    def __init__(self, engine, workers: int, timeout_s: float | None, progress: bool, via: str,
                 mm_per_px: float, window, counts: dict | None = None, align: str = "gate", views: int = 1,
                 weighs: str = "outflow"):
        self.engine, self.workers, self.timeout_s, self.progress = engine, workers, timeout_s, progress
        self.via, self.mm_per_px, self.window, self.align, self.views = via, mm_per_px, window, align, views
        self.weighs = weighs
        self.counts = counts if counts is not None else {"run_now": 0, "reused": 0, "sim_wall_s": 0.0}

    @classmethod
    def for_recording(cls, engine, workers: int, timeout_s: float | None, progress: bool, spec: DiagnoseSpec,
                      design: Design, recording: Recording) -> "Simulator":
        """A simulator measuring piles as ``spec`` says (via, views) and like ``recording``'s camera,
        gate and balance (its scale, its discharge alignment, what it weighs), with the design's
        flank-fit window."""
        from ricecal.diagnose.observables import alignment

        return cls(engine, workers, timeout_s, progress, spec.via, recording.camera.mm_per_px or DEFAULT_MM_PER_PX,
                   design.post.window, align=alignment(recording), views=spec.views,
                   weighs=recording.balance.weighs)

    def like(self, recording: Recording) -> "Simulator":
        """The same simulator measuring piles like ``recording``'s camera and balance (the counts shared)."""
        from ricecal.diagnose.observables import alignment

        return Simulator(self.engine, self.workers, self.timeout_s, self.progress, self.via,
                         recording.camera.mm_per_px or DEFAULT_MM_PER_PX, self.window, self.counts,
                         alignment(recording), self.views, recording.balance.weighs)

    def points(self, named: Sequence[tuple[str, Design]], keys: Sequence[str], min_ok: int = 2) -> dict[str, Point]:
        """Simulate every (label, design) x its seeds in one batch; measure the ok runs.

        A point with fewer than ``min_ok`` measured runs (ok, or jammed: the pile of what came out and
        the flow up to the hang-up, as a lab records a funnel that hung up) gets no table; a point of
        fewer seeds than ``min_ok`` (a one-seed probe) needs every one of them.
        """
        from ricecal.diagnose.simrun import MEASURED, observables_from_runs
        from ricecal.sim.statepoint import statepoints

        sps, owner = [], []
        for label, d in named:
            for sp in statepoints(d):
                sps.append(sp)
                owner.append(label)
        root = named[0][1].output_dir
        recs = self._batch(sps, root)
        # a failed run (a blow-up: a candidate's clumps may be lighter than the base's) is retried once at
        # RETRY_DT_SHARE of its step, not dropped; the retry is its own state point
        failed = [j for j, r in enumerate(recs) if (r.result or {}).get("status") == "failed"]
        if failed:
            again = self._batch([smaller_step(recs[j].prepared.statepoint) for j in failed], root)
            for j, r in zip(failed, again):
                self.counts["retried"] = self.counts.get("retried", 0) + 1
                self.counts["sim_wall_s"] += float((recs[j].result or {}).get("wall_time_s") or 0.0)
                log.warning("%s: run %s failed at dt_fraction %g; retried at %g: %s", owner[j], recs[j].run_dir,
                            recs[j].prepared.statepoint.simulation.dt_fraction,
                            r.prepared.statepoint.simulation.dt_fraction, (r.result or {}).get("status"))
                recs[j] = r
        out = {}
        for label, d in named:
            mine = [r for r, o in zip(recs, owner) if o == label]
            for r in mine:
                self.counts["reused" if r.skipped else "run_now"] += 1
                self.counts["sim_wall_s"] += float((r.result or {}).get("wall_time_s") or 0.0)
            statuses = tuple((r.result or {}).get("status", "missing") for r in mine)
            bad = [r for r, s in zip(mine, statuses) if s not in ("ok", "jammed")]
            for r in bad:  # a failed seed (e.g. a blow-up) is left out of the point, never measured
                res = r.result or {}
                log.warning("%s: run %s %s: %s", label, r.run_dir, res.get("status", "missing"),
                            " ".join(str(res.get("error", "")).split()))
            ok = [r.run_dir for r, s in zip(mine, statuses) if s in MEASURED]  # a hang-up is measured
            table, error = None, ""
            if ok and len(ok) >= min(min_ok, len(mine)):
                try:
                    obs = observables_from_runs(ok, via=self.via, mm_per_px=self.mm_per_px, label=label,
                                                window=self.window, align=self.align, views=self.views,
                                                weighs=self.weighs)
                    table = item_table(obs, keys)
                except RicecalError as err:  # e.g. a pile one grain high: no flank to photograph
                    error = " ".join(str(err).split())
                    log.warning("%s: its piles cannot be measured (%s); the point is left out", label, error)
            if len(ok) < len(mine) and not error:
                error = ", ".join(f"{statuses.count(k)} of {len(mine)} runs {k}" for k in sorted(set(statuses) - {"ok"}))
            out[label] = Point(label, d, table, len(ok), statuses, tuple(r.run_dir for r in mine), error)
        return out

    def _batch(self, sps, output_dir: Path) -> list:
        """Prepare and run ``sps`` in one batch of the store at ``output_dir``; refuse runs busy elsewhere."""
        from ricecal.sim.runner import prepare_all, run_batch
        from ricecal.sim.store import RunStore

        preps = prepare_all(sps, output_dir, getattr(self.engine, "processors", None))
        recs = run_batch(preps, RunStore(output_dir), self.engine, self.workers, self.timeout_s, self.window, False,
                         self.progress)
        busy = [r for r in recs if r.busy]
        if busy:
            raise RunError(f"{len(busy)} run(s) are being run by another process (e.g. {busy[0].run_dir}); "
                           "rerun diagnose when they have finished")
        return recs


def stable_step(design: Design, notes: list[str]) -> Design:
    """``design`` at a time step inside the project's stability limit for its lowest restitution.

    A ``dt_fraction`` above the measured limit (:func:`ricecal.sim.stability.measured_dt_limit`)
    is lowered to :func:`~ricecal.sim.stability.auto_dt_fraction` for every run of the diagnosis
    (base and candidates alike, so a signature is not a change of step) and ``notes`` says so.
    """
    from ricecal.sim.stability import auto_dt_fraction, measured_dt_limit

    dt = design.simulation.dt_fraction
    e = min(design.factors.restitution_rr, design.factors.restitution_rs)
    if isinstance(dt, str) or dt <= measured_dt_limit(e):
        return design
    safe = float(f"{auto_dt_fraction(e):.3g}")
    notes.append(f"the design's simulation.dt_fraction {dt:g} is above the stable limit "
                 f"{measured_dt_limit(e):.2f} at restitution {e:g}: every run of this diagnosis takes {safe:g}")
    return replace(design, simulation=replace(design.simulation, dt_fraction=safe))


def recorded_items(recording: Recording) -> tuple[list[str], pd.DataFrame]:
    """The recording measured once: the observable keys it has (in :data:`DIAG_KEYS` order) and its
    item table (:func:`ricecal.diagnose.attribution.item_table`)."""
    from ricecal.diagnose.observables import observables_from_recording

    recorded = observables_from_recording(recording)
    keys = [k for k in DIAG_KEYS if k in recorded.stats]
    return keys, item_table(recorded, keys)


# ---------------------------------------------------------------- the base design and its points
def design_for_recording(design: Design, rec: Recording, notes: list[str] | None = None) -> Design:
    """The design with the recording's rig, fill mass, mean grain (monodisperse, whole) and what
    else the lab knew: its gate's opening time, and its kernel mass (the clump density is set so
    that one clump weighs one kernel). ``notes`` gets a sentence on each, known or not, and on what
    the balance weighs (:func:`balance_note`)."""
    notes = notes if notes is not None else []
    g = rec.grain
    grain = replace(g, length_sd_mm=None, width_sd_mm=None, thickness_sd_mm=None)
    sample = SampleSpec(rec.sample if _is_token(rec.sample) else design.sample.label, grain,
                        design.sample.spheres_per_grain)
    out = replace(design, sample=sample, rig=rec.rig, fill_mass_g=rec.fill_mass_g)
    if rec.simulated_gate_opening_s is not None:
        out = replace(out, simulation=replace(out.simulation, gate_opening_s=rec.simulated_gate_opening_s))
    if rec.gate.known:
        notes.append(f"the recording's gate opened in {rec.gate.opening_s:g} s; the simulated gate opens in the same "
                     "time, and discharge times count from its first movement in both")
    else:
        notes.append("the recording does not say how its gate opened (gate: unknown): every discharge curve is "
                     "aligned at its first outflow (1 % of the mass out), so the start and end times count from "
                     "there and the two gates drop out")
    mass = rec.kernel_mass_mg
    from ricecal.sim.deck import mixture_for

    vol_m3 = mixture_for(out.sample)[0].clump.volume_mm3 * 1e-9
    if mass is not None:
        rho = float(f"{mass * 1e-6 / vol_m3:.6g}")
        f = Factors.from_mapping({"density_kg_m3": rho}, "thousand_kernel_weight_g", out.factors)
        out = replace(out, factors=f, runs=tuple(replace(r, density_kg_m3=rho) for r in out.runs))
        notes.append(f"kernel mass {mass:g} mg (thousand-kernel weight): the clump density is set to {rho:g} kg/m^3 "
                     f"so that one clump weighs one kernel ({rec.fill_mass_g / mass * 1e3:.0f} grains in the fill)")
    else:
        rho = out.factors.density_kg_m3
        notes.append(f"no kernel mass in the recording (thousand_kernel_weight_g): the clump weighs "
                     f"{rho * vol_m3 * 1e6:.3g} mg at the design's density {rho:g} kg/m^3; the fill's grain count "
                     "follows from it (add density_kg_m3 to diagnose.factors to calibrate it)")
    notes.append(balance_note(rec))
    return out


def balance_note(rec: Recording) -> str:
    """What the simulated balance weighs for ``rec``, and whether the recording said or ricecal assumed it."""
    half_mm = max(rec.rig.plate_radius_mm, rec.rig.top_diameter_mm / 2 + 10.0)
    if rec.balance.weighs == "plate":
        wide = (f"; the box is {half_mm:g} mm from the axis, wider than the plate (the funnel's top needs it), "
                "so a grain up to that far still counts") if half_mm > rec.rig.plate_radius_mm + 1e-9 else ""
        return (f"the recording's balance weighs what stays on the plate (balance.weighs: plate, radius "
                f"{rec.rig.plate_radius_mm:g} mm): the simulated balance counts the grains below the funnel still in "
                f"the simulation box, whose side walls stand at the plate's edge, and a grain that rolls off is not "
                f"weighed{wide}")
    said = "the recording says its balance weighs" if rec.balance.stated else \
        "the recording does not say what its balance weighs (balance.weighs); ricecal assumes"
    return (f"{said} everything that left the funnel (outflow), and so does the simulated balance; a balance "
            "that carries only the plate misses the grains that roll off its edge (write balance: {weighs: plate})")


def _is_token(s: str) -> bool:
    return bool(s) and all((c.isascii() and c.isalnum()) or c in "_-." for c in s)


def at(design: Design, factors: Sequence, coded: Sequence[float]) -> Design:
    """The design with its calibrated factors at ``coded`` levels (one run, its seeds)."""
    values = {f.key: float(f"{float(f.to_natural(c)):.6g}") for f, c in zip(factors, coded)}
    f = Factors.from_mapping(values, "diagnose.factors", design.factors)
    return replace(design, factors=f, runs=(f,))


def natural(factors: Sequence, coded: Sequence[float]) -> dict[str, float]:
    """Factors at a coded point in natural units, by factor key."""
    return {f.key: float(f.to_natural(c)) for f, c in zip(factors, coded)}


@dataclass(frozen=True)
class Calibrated:
    """The calibrated base model and what every later stage compares with.

    ``rec`` is the recording's item table and ``sd`` the pooled repeat scatter of every item;
    ``model`` the linear model of the observables on the coded ``factors`` around the box, and
    ``coded_cal`` the calibrated coded point, simulated as ``point``; ``base`` the residuals of
    that point against the recording.
    """

    sim: "Simulator"
    spec: DiagnoseSpec
    base_design: Design
    factors: tuple
    keys: list[str]
    rec: pd.DataFrame
    model: LinearModel
    coded_cal: np.ndarray
    point: Point
    sd: pd.Series
    base: pd.DataFrame
    fit_items: list[str]
    held_items: list[str]
    calibration: pd.DataFrame
    edge: list[str]
    instrument: pd.Series | None = None
    widened: bool = False  # the box was widened beyond diagnose.factors

    def natural(self, coded: np.ndarray) -> dict[str, float]:
        """The calibrated factors at a coded point, natural units, by factor key."""
        return natural(self.factors, coded)


#: A solution that moves by more than this (coded units) when the widened point joins the model is
#: simulated again.
RESOLVE_CODED = 0.15


def widen(factors: tuple, coded: np.ndarray) -> tuple:
    """The factors whose coded point lies on the box's edge, widened by the box's width beyond it.

    A factor at its high end (coded >= 0.999) gets ``high + (high - low)``, at its low end
    ``low - (high - low)``, each clipped to the factor's range for rice in the paper's Table 3
    (:data:`~ricecal.model.factors.FACTORS` ``low``..``high``, e.g. rice-rice friction 0.45..0.95):
    a base model that reaches a recording only with a value no rice has been measured at stands in
    for physics it lacks (a sliding friction of 1.05 absorbed 40 kJ/m^3 of cohesion; one of 0.15, a
    slippery plate), and the attribution, not the base, should find that. A box already beyond the
    Table 3 range is not narrowed; the others are unchanged.
    """
    out = []
    for f, c in zip(factors, np.asarray(coded, float)):
        info, width = FACTOR_BY_KEY[f.key], f.high - f.low
        lo, hi = f.low, f.high
        if c >= 0.999:
            hi = max(f.high, min(info.high, f.high + width))
        elif c <= -0.999:
            lo = min(f.low, max(info.low, f.low - width))
        out.append(f if (lo, hi) == (f.low, f.high) else f.with_levels(float(f"{lo:.6g}"), float(f"{hi:.6g}")))
    return tuple(out)


def calibrate(sim: Simulator, spec: DiagnoseSpec, design: Design, base_design: Design, factors: tuple,
              responses: tuple[str, ...], rec: pd.DataFrame, keys: list[str], held_scalars: list[str],
              notes: list[str]) -> Calibrated:
    """Stage 1: the factorial plus centre, its linear model, the calibrated point simulated.

    Raises
    ------
    RunError
        If too few calibration points, or the calibrated point, gave a measurable pile.
    """
    x = calibration_points(len(factors))
    dseeds = design.seeds[:spec.design_seeds]
    named = [(f"cal{j}", replace(at(base_design, factors, row), seeds=dseeds)) for j, row in enumerate(x)]
    cal = sim.points(named, keys, min_ok=1)
    tables = [cal[f"cal{j}"].table for j in range(len(x))]
    if sum(t is not None for t in tables) < len(factors) + 1:
        raise RunError("too few calibration points gave a measurable pile (jammed, failed or flat); narrow diagnose.factors")
    sd0 = pooled_sd([rec] + [t for t in tables if t is not None])
    empty = pd.DataFrame(columns=["mean"])
    model = fit_linear(x, [t if t is not None else empty for t in tables], list(rec.index))
    coded_cal = solve_calibration(model, rec, sd0, responses)

    def simulated(coded: np.ndarray) -> Point:
        return sim.points([("calibrated", at(base_design, factors, coded))], keys)["calibrated"]

    box, calp, widened_keys = factors, None, set()
    while True:  # a factor whose point lies on the box's edge is widened (once), the model refitted in the new box
        widened = tuple(f if f.key in widened_keys else w for f, w in zip(factors, widen(factors, coded_cal)))
        if widened == factors:
            break
        widened_keys |= {f.key for f, w in zip(factors, widened) if w != f}
        x = np.array([[w.to_coded(f.to_natural(c)) for f, w, c in zip(factors, widened, row)] for row in x])
        factors = widened
        model = fit_linear(x, [t if t is not None else empty for t in tables], list(rec.index))
        coded_cal = solve_calibration(model, rec, sd0, responses)
        notes.append(("the base calibration stopped at the edge of diagnose.factors; the box was widened by its own "
                      "width beyond that edge" if calp is None else
                      "the point reached the edge in a factor not yet widened; widened that factor too")
                     + " (within the factors' Table 3 range for rice) to "
                     + ", ".join(f"{f.key} {f.low:.4g}..{f.high:.4g}" for f in factors)
                     + ", the linear model re-expressed in it, and the point solved again")
        calp = simulated(coded_cal)
        if calp.table is None:
            break
        # the simulated point lies outside the sampled box: it joins the linear model
        x = np.vstack([x, coded_cal])
        tables = tables + [calp.table]
        model = fit_linear(x, [t if t is not None else empty for t in tables], list(rec.index))
        again = solve_calibration(model, rec, sd0, responses)
        if np.max(np.abs(again - coded_cal)) > RESOLVE_CODED:
            notes.append(f"refitted with the widened point, the solution moved by "
                         f"{np.max(np.abs(again - coded_cal)):.2f} coded units; simulated there")
            coded_cal = again
            nxt = simulated(coded_cal)
            calp = nxt if nxt.table is not None else calp
    if calp is None:
        calp = simulated(coded_cal)
    if calp.table is None:
        raise RunError(f"the calibrated point gave no measurable pile ({calp.error or 'too few settled runs'}); "
                       "narrow diagnose.factors or check the recording's rig")
    edge = [f"{f.key} {float(f.to_natural(c)):.4g} ({'low' if c < 0 else 'high'} end)"
            for f, c in zip(factors, coded_cal) if abs(c) >= 0.999]
    if edge:
        stuck = [f.key for f, w, c in zip(factors, widen(factors, coded_cal), coded_cal)  # widen() leaves it
                 if abs(c) >= 0.999 and abs(w.low - f.low) + abs(w.high - f.high) <= 1e-5 * (f.high - f.low)]
        notes.append(f"the base calibration stopped at the edge of {'the widened ' if factors != box else ''}"
                     f"diagnose.factors: {', '.join(edge)}; the base model cannot meet the recorded responses "
                     "inside it (a sign of missing physics"
                     + (f"; {', '.join(stuck)} cannot widen beyond its Table 3 range for rice" if stuck else "") + ")")
    sd = pooled_sd([rec, calp.table] + [t for t in tables[:len(cal)] if t is not None])
    cam = instrument_sd(spec.instrument)
    base = residuals(rec, calp.table, sd, "base", cam)
    held_items = [i for i in base.index if (i in held_scalars) or (PROFILE in spec.held_out and i.startswith(PROFILE))]
    fit_items = [i for i in keys if i not in held_scalars and i in base.index]
    calibration = pd.DataFrame([{"point": f"cal{j}", **{f"{f.symbol}_coded": c for f, c in zip(factors, row)},
                                 **natural(factors, row),
                                 "n_ok": cal[f"cal{j}"].n_ok,
                                 **({r: tables[j].loc[r, "mean"] for r in responses if r in tables[j].index}
                                    if tables[j] is not None else {})} for j, row in enumerate(x[:len(cal)])])
    return Calibrated(sim, spec, base_design, factors, keys, rec, model, coded_cal, calp, sd, base, fit_items,
                      held_items, calibration, edge, cam, widened=factors != box)
