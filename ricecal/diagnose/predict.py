"""``ricecal predict RECORDING --design DESIGN.yaml``: a model at given parameters against a recording.

Nothing is fitted. The design's physics (its factors, contact model, clump and time step) is
simulated at the recording's rig, fill mass and grain (the clump density set from the
thousand-kernel weight when the recording has one, as :func:`ricecal.diagnose.base.design_for_recording`
does for a diagnosis), with every seed of the design, and each observable of the recording is
compared with it as a diagnosis compares its base model: z = (simulated - recorded) / SE, the
scatter of one repeat pooled over the recording and the simulations, and chi2 over the scalar
observables and the flank profile. The ``diagnose:`` section of the design, if any, says how the
simulated piles are measured (``via``, ``views``, ``instrument``); nothing else of it is used.

This is the question "does this model, with these parameters, reproduce that test?" -- of a
calibration's answer on a recording it was not calibrated to, or of two LIGGGHTS decks of one
rig at the same nominal physics (``campaigns/independent/``).
"""

from __future__ import annotations

import json
import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd
from scipy import stats

from ricecal.diagnose.attribution import chi2, pooled_sd, residuals
from ricecal.diagnose.base import Point, Simulator, design_for_recording, recorded_items, stable_step
from ricecal.diagnose.spec import parse_diagnose
from ricecal.errors import ResultError
from ricecal.measure.recording import Recording
from ricecal.model.design import Design

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Prediction:
    """A design simulated at a recording's rig and compared with it (nothing fitted).

    Attributes
    ----------
    recording : Recording
        The recording.
    design : Design
        The design as simulated (the recording's rig, fill, grain and kernel mass).
    residuals : pandas.DataFrame
        One row per item (:func:`ricecal.diagnose.attribution.residuals`).
    point : Point
        The simulated seeds (run folders, statuses).
    views : int
        Camera azimuths each simulated pile was measured from.
    notes : list of str
        What was assumed or adjusted, in words.
    counts : dict
        Runs run now and reused, and their wall time, s.
    """

    recording: Recording
    design: Design
    residuals: pd.DataFrame
    point: Point
    views: int
    notes: list[str]
    counts: dict

    def chi2(self, kind: str | None = None) -> tuple[float, int, float]:
        """chi2 over the items of ``kind`` (``"scalar"``, ``"profile"``, None: both), the items
        counted and its upper-tail p-value."""
        items = [i for i in self.residuals.index if kind is None or self.residuals.loc[i, "kind"] == kind]
        c2, m = chi2(self.residuals, items)
        return c2, m, (float(stats.chi2.sf(c2, m)) if m else math.nan)

    def scalars(self) -> pd.DataFrame:
        """The scalar rows: recorded and simulated means, their n, the residual, SE and z."""
        df = self.residuals[self.residuals["kind"] == "scalar"]
        return df[["recorded", "n_recorded", "simulated", "n_simulated", "residual", "se", "z", "unit"]]


def predict(recording: Recording, design: Design, engine, workers: int, timeout_s: float | None = None,
            progress: bool = True) -> Prediction:
    """Simulate ``design`` at ``recording``'s rig and compare every observable (module docstring).

    Raises
    ------
    ResultError
        If no seed gave a measurable pile.
    """
    from ricecal.diagnose.instrument import instrument_sd

    spec = parse_diagnose(design.extra.get("diagnose"), design.source, max(len(design.seeds), 2))
    notes: list[str] = []
    d = stable_step(design_for_recording(design, recording, notes), notes)
    keys, rec = recorded_items(recording)
    sim = Simulator.for_recording(engine, workers, timeout_s, progress, spec, design, recording)
    pt = sim.points([("model", d)], keys, min_ok=1)["model"]
    if pt.table is None:
        raise ResultError(f"no seed of the design gave a measurable pile at {recording.folder.name}'s rig "
                          f"({pt.error or ', '.join(pt.statuses)})")
    if pt.error:
        notes.append(f"the simulated point: {pt.error}")
    sd = pooled_sd([rec, pt.table])
    res = residuals(rec, pt.table, sd, "simulated", instrument_sd(spec.instrument))
    return Prediction(recording, d, res, pt, spec.views, notes, dict(sim.counts))


# ---------------------------------------------------------------- writing it
def _fmt(x, f="{:.3g}") -> str:
    return "—" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f.format(x)


def markdown(p: Prediction, figure: Path | None = None) -> str:
    """The report: what was simulated, the scalar table, chi2 of scalars and profile, notes."""
    f = p.design.factors
    c_s, m_s, p_s = p.chi2("scalar")
    c_p, m_p, p_p = p.chi2("profile")
    lines = [f"# {p.recording.folder.name} predicted by {p.design.name}", "",
             f"Nothing fitted: the design's physics at the recording's rig ({p.recording.fill_mass_g:g} g, outlet "
             f"Ø{p.recording.rig.outlet_diameter_mm:g} mm, {p.recording.rig.outlet_height_mm:g} mm above the plate, "
             f"tube {p.recording.rig.tube_length_mm:g} mm), {len(p.design.seeds)} seed(s), "
             f"{p.point.n_ok} measured; each simulated pile seen from {p.views} camera azimuth(s).", "",
             "Factors: " + ", ".join(f"{k} {getattr(f, k):g}" for k in ("friction_rr", "rolling_rr", "friction_rs",
                                                                          "rolling_rs", "restitution_rr",
                                                                          "restitution_rs", "density_kg_m3",
                                                                          "shear_modulus_mpa", "poisson_ratio")), "",
             "| observable | recorded | n | simulated | n | simulated − recorded | SE | z |",
             "|---|---|---|---|---|---|---|---|"]
    for item, r in p.scalars().iterrows():
        lines.append(f"| {item} ({r['unit']}) | {_fmt(r['recorded'], '{:.4g}')} | {r['n_recorded']} | "
                     f"{_fmt(r['simulated'], '{:.4g}')} | {r['n_simulated']} | {_fmt(r['residual'], '{:+.3g}')} | "
                     f"{_fmt(r['se'])} | {_fmt(r['z'], '{:+.1f}')} |")
    lines += ["", f"chi2: scalars {c_s:.1f} on {m_s} (p {_fmt(p_s, '{:.2g}')}); flank profile {c_p:.1f} on {m_p} "
              f"(p {_fmt(p_p, '{:.2g}')}).", ""]
    if figure is not None:
        lines += [f"![discharge and profile]({figure.name})", ""]
    if p.notes:
        lines += ["Notes:", ""] + [f"- {n}" for n in p.notes] + [""]
    lines += [f"Runs: {p.counts.get('run_now', 0)} run now, {p.counts.get('reused', 0)} reused "
              f"({p.counts.get('sim_wall_s', 0.0) / 60:.1f} min of LIGGGHTS wall time)."]
    return "\n".join(lines) + "\n"


def _figure(p: Prediction, path: Path) -> Path | None:
    """Discharge curves (recorded repeats and simulated seeds, aligned alike) and folded profiles."""
    from ricecal.diagnose.observables import alignment
    from ricecal.diagnose.simrun import load_finished_run
    from ricecal.figures import plt, save_png
    from ricecal.measure.discharge import align, curve_from_frame
    from ricecal.measure.recording import read_discharge_csv

    how = alignment(p.recording)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 4))
    for k, path_csv in enumerate(p.recording.discharge):
        c = align(curve_from_frame(read_discharge_csv(path_csv), str(path_csv)), how)
        ax.plot(c.t_s, c.mass_g, color="k", lw=1, label="recorded" if k == 0 else None)
    for k, d in enumerate(p.point.run_dirs):
        try:
            c = load_finished_run(d, ("ok", "jammed"), p.recording.balance.weighs).balance_curve()
        except Exception as err:  # noqa: BLE001 - a figure never fails the report
            log.warning("%s: no discharge curve for the figure: %s", d, err)
            continue
        if c is not None:
            c = align(c, how)
            ax.plot(c.t_s, c.mass_g, color="C1", lw=1, label="simulated" if k == 0 else None)
    ax.set_xlabel("time from " + ("the gate" if how == "gate" else "first outflow") + " (s)")
    ax.set_ylabel("discharged mass (g)")
    ax.legend()
    prof = p.residuals[p.residuals["kind"] == "profile"]
    bx.errorbar(prof["r"], prof["recorded"], yerr=prof["se"], color="k", fmt="o-", ms=3, label="recorded ± SE")
    bx.plot(prof["r"], prof["simulated"], "s-", color="C1", ms=3, label="simulated")
    bx.set_xlabel("r / base radius")
    bx.set_ylabel("folded flank height (mm)")
    bx.legend()
    fig.tight_layout()
    return save_png(fig, path)


def write_prediction(p: Prediction, out_dir: str | Path) -> Path:
    """Write ``prediction.md``, ``prediction.json``, ``residuals.csv`` and ``prediction.png``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    p.residuals.to_csv(out / "residuals.csv")
    fig = _figure(p, out / "prediction.png")
    (out / "prediction.md").write_text(markdown(p, fig), encoding="utf-8")
    c_s, m_s, p_s = p.chi2("scalar")
    c_p, m_p, p_p = p.chi2("profile")
    doc = {"recording": p.recording.folder.name, "design": p.design.name, "seeds": list(p.design.seeds),
           "n_ok": p.point.n_ok, "views": p.views, "factors": p.design.factors.to_dict(),
           "chi2": {"scalar": [c_s, m_s, p_s], "profile": [c_p, m_p, p_p]},
           "scalars": {i: {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                           for k, v in r.items()} for i, r in p.scalars().iterrows()},
           "runs": [Path(d).name for d in p.point.run_dirs], "notes": p.notes, "counts": p.counts}
    (out / "prediction.json").write_text(json.dumps(doc, indent=1, default=float), encoding="utf-8")
    return out / "prediction.md"


def predict_command(recordings: Sequence[str | Path], design_path: str | Path, out_dir: str | Path | None = None,
                    workers: int | None = None, timeout_s: float | None = None,
                    progress: bool = True) -> list[tuple[Prediction, Path]]:
    """Implementation of ``ricecal predict``: each recording predicted and written.

    The reports go to ``out_dir/<recording folder>`` (default: the design's output folder,
    ``predict-<recording folder>``).
    """
    from ricecal.measure.recording import load_recording
    from ricecal.model.design import load_design
    from ricecal.sim.launcher import Liggghts
    from ricecal.sim.site import load_site

    design = load_design(design_path)
    recs = [load_recording(r) for r in recordings]  # every recording validated before any run
    site = load_site()
    engine = Liggghts(site)
    out = []
    for rec in recs:
        p = predict(rec, design, engine, workers or site.workers, timeout_s or site.timeout_s, progress)
        folder = Path(out_dir) / rec.folder.name if out_dir else design.output_dir / f"predict-{rec.folder.name}"
        out.append((p, write_prediction(p, folder)))
    return out
