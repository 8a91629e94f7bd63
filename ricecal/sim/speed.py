"""What the speed options cost and change: ``make bench-full`` and ``make speed-check``.

The options (:data:`OPTIONS`) are design keys: ``simulation.dt_fraction: auto`` (the time step from
the measured stability limit) and ``simulation.reuse_fill`` (a shared settled fill); MPI ranks per
run are a site setting. Both functions run through the normal run store, so a second call reuses
every run, and report what each run's own files say (wall time per stage from ``log.liggghts``,
physics from ``result.json``).

* :func:`bench_full`: one full-scale run per design (the paper's 40 g test), the default deck and
  the fast one side by side (one core each, at the same time), then the fast one on MPI ranks;
  wall and simulated time per stage (fill, discharge, settle), sphere-steps per second, and the
  front and azimuthal AOR, pile height and discharge rate beside them.
* :func:`speed_check`: every option on its own and together on a mid-size rig with several seeds,
  each against the default deck: the seed means of the azimuthal AOR, pile height and discharge
  rate, their difference in standard errors, and the wall time.
"""

from __future__ import annotations

import logging
import math
import re
from dataclasses import replace
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd

from ricecal.errors import InputError
from ricecal.model.design import AUTO, Design
from ricecal.sim.deck import FILLS_DIR
from ricecal.sim.launcher import LOG_NAME, Liggghts
from ricecal.sim.runner import RunRecord, prepare_all, run_batch
from ricecal.sim.statepoint import statepoints
from ricecal.sim.store import RunStore

log = logging.getLogger(__name__)

#: The speed options, each as the ``simulation:`` keys it sets; ``default`` is the deck as shipped.
OPTIONS: dict[str, dict[str, Any]] = {
    "default": {},
    "dt auto": {"dt_fraction": AUTO},
    "reuse fill": {"reuse_fill": True},
    "fast": {"dt_fraction": AUTO, "reuse_fill": True},
}
#: The physics compared (result.json keys) and the runs' cost.
PHYSICS = ("aor_deg", "aor_multiview_deg", "aor_azimuthal_deg", "pile_height_mm", "discharge_rate_g_s")
#: |difference| / standard error under which a change counts as within the seed scatter.
WITHIN_SE = 2.0
_LOOP = re.compile(r"Loop time of ([0-9.eE+-]+) on")


def with_option(design: Design, option: str) -> Design:
    """``design`` with the ``simulation:`` keys of one of :data:`OPTIONS`."""
    return replace(design, simulation=replace(design.simulation, **OPTIONS[option]))


def stage_times(run_dir: Path) -> dict[str, float]:
    """Wall time of LIGGGHTS' time stepping per stage of one run, s, from its ``log.liggghts``.

    The stages are split at the deck's ``RICECAL gate_open`` and ``RICECAL discharge_end`` lines:
    ``fill`` (or the re-settle of a shared fill), ``discharge`` (gate, flow and taps), ``settle``.
    """
    text = (Path(run_dir) / LOG_NAME).read_text(errors="replace") if (Path(run_dir) / LOG_NAME).is_file() else ""
    gate = text.find("RICECAL gate_open")
    end = text.find("RICECAL discharge_end")
    out = {"fill": 0.0, "discharge": 0.0, "settle": 0.0}
    for m in _LOOP.finditer(text):
        p = m.start()
        stage = "fill" if gate < 0 or p < gate else "discharge" if end < 0 or p < end else "settle"
        out[stage] += float(m.group(1))
    return out


def _row(rec: RunRecord, label: str, store_root: Path) -> dict[str, Any]:
    r = rec.result or {}
    walls = stage_times(rec.run_dir)
    fill = r.get("fill") or {}
    fill_wall = stage_times(store_root / FILLS_DIR / fill["statepoint_hash"])["fill"] if fill else 0.0
    t_gate, t_empty, t_end = (r.get(k) for k in ("t_gate_s", "t_empty_s", "sim_time_s"))
    t0 = (fill.get("t_gate_s") or 0.0) if fill else 0.0
    steps = (t_end - t0) / r["dt_s"] if t_end is not None and r.get("dt_s") else math.nan
    loop = sum(walls.values())
    return {
        "option": label, "seed": rec.prepared.statepoint.seed, "statepoint_hash": rec.prepared.hash,
        "status": r.get("status"), "processors": "x".join(map(str, rec.prepared.statepoint.processors)),
        "dt_fraction": r.get("dt_fraction"), "n_spheres": r.get("n_spheres"),
        "wall_s": r.get("wall_time_s"), "wall_fill_s": walls["fill"], "wall_discharge_s": walls["discharge"],
        "wall_settle_s": walls["settle"], "shared_fill_wall_s": fill_wall,
        "sim_fill_s": (t_gate - t0) if t_gate is not None else math.nan,
        "sim_discharge_s": (t_empty - t_gate) if None not in (t_empty, t_gate) else math.nan,
        "sim_settle_s": (t_end - t_empty) if None not in (t_end, t_empty) else math.nan,
        "sphere_steps_per_s": (r.get("n_spheres") or 0) * steps / loop if loop else math.nan,
        "taps": r.get("taps"), **{k: r.get(k) for k in PHYSICS},
    }


def _run(labelled: Sequence[tuple[Design, str]], engine: Liggghts, workers: int) -> list[dict[str, Any]]:
    """Run the designs (one store: the first one's output) as one batch; a row per run, labelled."""
    root = labelled[0][0].output_dir
    preps, labels = [], []
    for design, label in labelled:
        for p in prepare_all(statepoints(design), design.output_dir, engine.processors):
            preps.append(p)
            labels.append(label)
    recs = run_batch(preps, RunStore(root), engine, workers, None, labelled[0][0].post.window, False, False)
    return [_row(rec, label, Path(root)) for rec, label in zip(recs, labels)]


def bench_full(designs: Sequence[Design], engine: Liggghts, mpi_engine: Liggghts | None = None) -> pd.DataFrame:
    """The default deck against the fast one (and the fast one on MPI ranks), one run per design.

    For each design, the default and the ``fast`` option run at the same time, one core each; then,
    with ``mpi_engine``, the fast one on its ranks alone (it starts from the same shared fill).
    """
    rows = []
    for design in designs:
        fast = with_option(design, "fast")
        runs = _run([(with_option(design, "default"), "default"), (fast, "fast")], engine, 2)
        if mpi_engine is not None and mpi_engine.ranks > 1:
            runs += _run([(fast, f"fast, {mpi_engine.ranks} ranks")], mpi_engine, 1)
        rows += [{"design": design.name, **row} for row in runs]
    return pd.DataFrame(rows)


def speed_check(design: Design, engine: Liggghts, workers: int, mpi_engine: Liggghts | None = None,
                options: Sequence[str] | None = None) -> pd.DataFrame:
    """Every option (and MPI ranks) on the design's seeds: one row per run. ``options``: a subset of
    :data:`OPTIONS`, ``default`` first (None: all).

    Raises
    ------
    InputError
        If an option is not in :data:`OPTIONS` or ``default`` is not the first.
    """
    options = tuple(OPTIONS) if options is None else tuple(options)
    unknown = [o for o in options if o not in OPTIONS]
    if unknown or not options or options[0] != "default":
        raise InputError(f"speed-check --options: {', '.join(map(repr, unknown)) or repr(options)}: give "
                         f"'default' first, then any of {', '.join(repr(o) for o in OPTIONS if o != 'default')}")
    rows = []
    for option in options:
        rows += _run([(with_option(design, option), option)], engine, workers)
    if mpi_engine is not None and mpi_engine.ranks > 1:
        rows += _run([(design, f"{mpi_engine.ranks} ranks")], mpi_engine, max(1, workers // mpi_engine.ranks))
    return pd.DataFrame(rows)


def compare_options(runs: pd.DataFrame, reference: str = "default") -> pd.DataFrame:
    """Per option: seed mean and sd of each physics key, the difference from ``reference`` in standard
    errors of the difference (sd of each over sqrt(n)), and the mean wall time with its ratio."""
    ok = runs[runs["status"] == "ok"]
    ref = ok[ok["option"] == reference]
    out = []
    for option, grp in ok.groupby("option", sort=False):
        row: dict[str, Any] = {"option": option, "n": len(grp), "wall_s": grp["wall_s"].mean(),
                               "speed_up": ref["wall_s"].mean() / grp["wall_s"].mean()}
        worst = 0.0
        for k in PHYSICS:
            a, b = pd.to_numeric(grp[k], errors="coerce").dropna(), pd.to_numeric(ref[k], errors="coerce").dropna()
            row[f"{k}_mean"], row[f"{k}_sd"] = a.mean(), a.std(ddof=1) if len(a) > 1 else math.nan
            se = math.sqrt((a.var(ddof=1) / len(a) if len(a) > 1 else 0) + (b.var(ddof=1) / len(b) if len(b) > 1 else 0))
            z = (a.mean() - b.mean()) / se if se > 0 else math.nan
            row[f"{k}_z"] = z
            if k != "aor_deg" and np.isfinite(z):  # the front AOR of one photograph is too noisy to judge by
                worst = max(worst, abs(z))
        row["within_scatter"] = bool(worst < WITHIN_SE) if option != reference else True
        out.append(row)
    return pd.DataFrame(out)


def _f(x: Any, fmt: str = ".2f") -> str:
    return "—" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, fmt)


def bench_full_text(table: pd.DataFrame) -> str:
    """The ``make bench-full`` report: one block per design, one column per deck, ratios to the default."""
    lines = []
    for name, grp in table.groupby("design", sort=False):
        grp = grp.reset_index(drop=True)
        base = grp.iloc[0]
        cols = list(grp["option"])
        lines.append(f"{name}: {int(base['n_spheres'] or 0)} spheres")
        head = f"{'':30s}" + "".join(f"{c:>20s}" for c in cols)
        lines.append(head)

        def line(label: str, key: str, fmt: str = ".1f", ratio: bool = False) -> None:
            vals = "".join(f"{_f(grp[key].iloc[i], fmt):>20s}" for i in range(len(grp)))
            if ratio:
                vals += "   ratio " + " ".join(_f(base[key] / grp[key].iloc[i] if grp[key].iloc[i] else math.nan)
                                           for i in range(1, len(grp)))
            lines.append(f"{label:30s}{vals}")

        line("status", "status", "s")
        line("dt / Rayleigh time", "dt_fraction", ".2f")
        line("wall time, s", "wall_s", ".0f", ratio=True)
        line("  shared fill (once), s", "shared_fill_wall_s", ".0f")
        line("  wall fill / re-settle, s", "wall_fill_s", ".0f")
        line("  wall discharge, s", "wall_discharge_s", ".0f")
        line("  wall settle, s", "wall_settle_s", ".0f")
        line("simulated fill, s", "sim_fill_s", ".3f")
        line("simulated discharge, s", "sim_discharge_s", ".3f")
        line("simulated settle, s", "sim_settle_s", ".3f")
        line("sphere-steps per s", "sphere_steps_per_s", ".3g")
        line("AOR front, deg", "aor_deg", ".2f")
        line("AOR multi-view, deg", "aor_multiview_deg", ".2f")
        line("AOR azimuthal, deg", "aor_azimuthal_deg", ".2f")
        line("pile height, mm", "pile_height_mm", ".2f")
        line("discharge rate, g/s", "discharge_rate_g_s", ".2f")
        line("taps", "taps", ".0f")
        lines.append("")
    return "\n".join(lines)


def speed_check_text(runs: pd.DataFrame) -> str:
    """The ``make speed-check`` report: each option against the default deck."""
    cmp = compare_options(runs)
    lines = [f"{'option':16s} {'n':>2s} {'wall s':>7s} {'speed-up':>8s}  "
             + "  ".join(f"{k:>26s}" for k in PHYSICS) + "  within scatter"]
    for _, r in cmp.iterrows():
        cells = [f"{_f(r[f'{k}_mean'])} ± {_f(r[f'{k}_sd'])} ({_f(r[f'{k}_z'], '+.1f')} se)" for k in PHYSICS]
        lines.append(f"{r['option']:16s} {int(r['n']):2d} {_f(r['wall_s'], '.0f'):>7s} {_f(r['speed_up']):>8s}  "
                     + "  ".join(f"{c:>26s}" for c in cells) + f"  {'yes' if r['within_scatter'] else 'NO'}")
    lines.append(f"(se: standard error of the difference from the default deck over the seeds; within scatter: "
                 f"azimuthal AOR, pile height and discharge rate all within {WITHIN_SE:g} se)")
    return "\n".join(lines)
