"""Which AOR to calibrate: the front view, the multi-view AOR and the azimuthal profile side by side.

``ricecal compare-responses DESIGN.yaml RECORDS`` measures, from a campaign's committed run records
(no run is made):

* **seed scatter**: at every state point run with at least five seeds (the CCD's centre
  replicates, the verification), the sd between seeds of each response and the mean offset of
  the azimuthal profile from the multi-view AOR (:func:`seed_scatter`);
* **the CCD on each response**: the campaign's own chain rebuilt from the records with
  ``campaign.response`` set to each response in turn: R², lack of fit and the solved factor's
  calibration interval (:func:`ccd_on_responses`);
* **cost for the same precision**: the replicates a verification needs for a 95 % interval of
  the mean as narrow as the 3 % criterion at each response's scatter, and their core-hours at
  the records' CPU time a run (:func:`cost_for_precision`).

A response a run does not hold (a run measured before it existed) leaves that run out of its
column; the CCD on a response is fitted only where every CCD run holds it.
"""

from __future__ import annotations

import json
import logging
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from ricecal.calibrate.verdict import replicates_to_resolve
from ricecal.errors import InputError
from ricecal.fileio import markdown_table
from ricecal.model.design import Design, load_design, read_design_mapping
from ricecal.model.factors import FACTOR_TABLE
from ricecal.sim.store import RESULT_NAME, STATEPOINT_NAME, RunStore, restore_runs

log = logging.getLogger(__name__)

#: The three measurements of one pile, as result.json names them.
RESPONSES = {"aor_deg": "front view", "aor_multiview_deg": "multi-view", "aor_azimuthal_deg": "azimuthal profile"}
#: State points with at least this many ok seeds enter the seed-scatter table.
MIN_SEEDS = 5


def records_table(folder: str | Path, extra: tuple[str, ...] = ()) -> pd.DataFrame:
    """One row per run of a records folder (or run store): hash, seed, the nine factors, status,
    the three responses and the result keys ``extra`` (NaN where a run does not hold one), wall and
    CPU time (s)."""
    rows = []
    for h in RunStore(Path(folder)).complete_hashes():
        d = Path(folder) / h
        sp = json.loads((d / STATEPOINT_NAME).read_text())["statepoint"]
        res = json.loads((d / RESULT_NAME).read_text())
        rows.append({"statepoint_hash": h, "seed": sp["seed"], **sp["factors"], "status": res.get("status"),
                     **{k: res.get(k, np.nan) for k in (*RESPONSES, *extra)},
                     "wall_time_s": res.get("wall_time_s"), "cpu_time_s": res.get("cpu_time_s")})
    if not rows:
        raise InputError(f"{folder}: no run records (statepoint.json and result.json per run folder)")
    df = pd.DataFrame(rows)
    for k in (*RESPONSES, *extra):
        df[k] = pd.to_numeric(df[k], errors="coerce")
    return df


def seed_scatter(table: pd.DataFrame, min_seeds: int = MIN_SEEDS) -> pd.DataFrame:
    """Per state point (the nine factors) with ``min_seeds`` or more ok runs: the seeds, and for
    each response the runs holding it, their mean and sd between seeds (deg); the azimuthal
    profile's mean offset from the multi-view AOR over the runs holding both (deg)."""
    keys = [f.key for f in FACTOR_TABLE]
    cols = ["seeds", *[f"{k}_{x}" for k in RESPONSES for x in ("n", "mean", "sd")], "azimuthal_minus_multiview_deg"]
    ok = table[table["status"] == "ok"]
    out = []
    for point, g in ok.groupby(keys):
        if len(g) < min_seeds:
            continue
        row = {**dict(zip(keys, point)), "seeds": len(g)}
        for k in RESPONSES:
            v = g[k].dropna()
            row.update({f"{k}_n": len(v), f"{k}_mean": float(v.mean()) if len(v) else np.nan,
                        f"{k}_sd": float(v.std(ddof=1)) if len(v) > 1 else np.nan})
        both = (g["aor_azimuthal_deg"] - g["aor_multiview_deg"]).dropna()
        row["azimuthal_minus_multiview_deg"] = float(both.mean()) if len(both) else np.nan
        out.append(row)
    return pd.DataFrame(out, columns=[*keys, *cols])


def _with_response(design: Design, response: str, root: Path, pins: dict | None = None) -> Design:
    """The campaign file of ``design`` with ``campaign.response`` set, its store under ``root``; ``pins``
    holds the screening's factors and the path (start, step, centre step) of the campaign as it ran,
    so every response is fitted on the same CCD."""
    raw = read_design_mapping(design.source)
    camp = {**raw["campaign"], "response": response, "folder": f"compare-{response}"}
    if pins:
        camp["screening"] = {**(camp.get("screening") or {}), "significant": pins["selected"]}
        camp["steepest_ascent"] = {**(camp.get("steepest_ascent") or {}), "centre": pins["centre"],
                                   "start": pins["start"], "step": pins["step"]}
    raw["campaign"] = camp
    raw["output"] = str(root / "store")
    path = root / f"{response}-{Path(design.source).name}"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return load_design(path)


def ccd_on_responses(design: Design, records: str | Path, responses=tuple(RESPONSES)) -> pd.DataFrame:
    """The campaign's chain rebuilt from ``records`` on each response (runs nothing): one row per
    response with the CCD's R², lack-of-fit p and runs, the solved factor's calibration interval
    and whether every CCD run held the response. The campaign's own response goes first; the
    others keep its screened factors and the path's centre step, so all are fitted on one CCD."""
    from ricecal.calibrate.chain import run_campaign
    from ricecal.calibrate.spec import DEFAULT_RESPONSE

    own = (design.extra or {}).get("campaign", {}).get("response", DEFAULT_RESPONSE)
    order = [own, *[r for r in responses if r != own]]
    rows, pins = [], None
    with tempfile.TemporaryDirectory(prefix="ricecal-compare-") as tmp:
        root = Path(tmp)
        for i, resp in enumerate(order):
            d = _with_response(design, resp, root, pins)
            if i == 0:
                restore_runs(records, RunStore(d.output_dir))
            out = root / resp
            run_campaign(d, None, 1, progress=False, stored_only=True, out=out, say=log.debug, warn=log.debug,
                         front_fallback=True)
            if i == 0:
                try:
                    path = json.loads((out / "steepest_ascent.json").read_text())
                    pins = {"selected": json.loads((out / "screening.json").read_text())["selected"],
                            "centre": int(path["best_step"]), "start": path["start"], "step": path["step"]}
                except (OSError, KeyError, ValueError):
                    pins = None
            rows.append(_ccd_row(resp, out))
    return pd.DataFrame(rows)


def _ccd_row(resp: str, out: Path) -> dict:
    row = {"response": resp, "measurement": RESPONSES[resp]}
    try:
        fit = json.loads((out / "ccd.json").read_text())["fit"]
        runs = pd.read_csv(out / "ccd_runs.csv")
    except (OSError, KeyError, ValueError):
        return {**row, "note": "no CCD in the records"}
    anova = {a["source"]: a for a in fit["anova"]}
    held = bool((runs["response_from"] == resp).all()) if "response_from" in runs else True
    row.update(n_runs=fit["n_runs"], r_squared=fit["r_squared"],
               lack_of_fit_p=(anova.get("Lack of fit") or {}).get("p"), every_run_holds_it=held)
    try:
        target = json.loads((out / "target.json").read_text())
    except (OSError, ValueError):
        return {**row, "note": "the surface was not solved"}
    iv = target.get("interval") or {}
    row.update(solved=iv.get("factor"), solution=iv.get("value"), interval_low=iv.get("low"),
               interval_high=iv.get("high"), low_open=iv.get("low_open"), high_open=iv.get("high_open"),
               **{f"point_{k}": v for k, v in target.get("natural", {}).items()})
    return row


def cost_for_precision(scatter: pd.DataFrame, table: pd.DataFrame, target_deg: float,
                       tol_pct: float = 3.0) -> pd.DataFrame:
    """Per response: the pooled seed sd over the scatter table's points, the replicates whose 95 %
    interval of the mean is as narrow as ``tol_pct`` of the target, and their core-hours at the
    records' median CPU time of a run (wall time where CPU was not recorded)."""
    cpu = pd.to_numeric(table["cpu_time_s"], errors="coerce").fillna(pd.to_numeric(table["wall_time_s"], errors="coerce"))
    per_run_h = float(np.nanmedian(cpu)) / 3600 if cpu.notna().any() else float("nan")
    rows = []
    for k, what in RESPONSES.items():
        have = scatter[scatter[f"{k}_n"] > 1]
        sds, n = have[f"{k}_sd"].to_numpy(float), have[f"{k}_n"].to_numpy(float)
        pooled = float(np.sqrt(np.sum((n - 1) * sds ** 2) / np.sum(n - 1))) if len(n) else float("nan")
        need = replicates_to_resolve(pooled, tol_pct / 100 * target_deg)
        rows.append({"response": k, "measurement": what, "pooled_seed_sd_deg": pooled, "points": len(n),
                     "runs_for_3pct_interval": need, "core_hours": need * per_run_h if need else None,
                     "core_hours_per_run": per_run_h})
    return pd.DataFrame(rows)


@dataclass(frozen=True)
class ResponseComparison:
    """What :func:`compare_responses` measured (tables as written to CSV)."""

    scatter: pd.DataFrame
    ccd: pd.DataFrame
    cost: pd.DataFrame

    def to_markdown(self) -> str:
        """The three tables as Markdown."""
        def md(df: pd.DataFrame) -> str:
            return markdown_table(df, "{:.4g}") if len(df) else "(none)"
        return "\n\n".join(["### Seed scatter at the points run with several seeds", md(self.scatter),
                            "### The CCD on each response", md(self.ccd),
                            "### Runs and core-hours for a verification interval as narrow as ±3 %", md(self.cost)])


def compare_responses(design: Design, records: str | Path, out: str | Path | None = None) -> ResponseComparison:
    """Seed scatter, the CCD and the cost on each response, from a campaign's records (runs nothing);
    with ``out``, writes ``scatter.csv``, ``ccd.csv``, ``cost.csv`` and ``comparison.md`` there."""
    if not (design.extra or {}).get("campaign"):
        raise InputError(f"{design.source}: not a campaign file (no campaign: section)")
    table = records_table(records)
    scatter = seed_scatter(table)
    target = float(design.extra["campaign"]["target_aor_deg"])
    res = ResponseComparison(scatter, ccd_on_responses(design, records), cost_for_precision(scatter, table, target))
    if out is not None:
        o = Path(out)
        o.mkdir(parents=True, exist_ok=True)
        res.scatter.to_csv(o / "scatter.csv", index=False)
        res.ccd.to_csv(o / "ccd.csv", index=False)
        res.cost.to_csv(o / "cost.csv", index=False)
        (o / "comparison.md").write_text(res.to_markdown() + "\n")
    return res
