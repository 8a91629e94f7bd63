"""ricecal (LIGGGHTS) against the paper's own EDEM angles of repose.

The paper publishes the AOR of its six steepest-ascent settings (Table 6, one EDEM run
each) and of its verification (three replicates per variety at the calibrated point). This
module collects ricecal's results for campaign files that run those settings
(``campaigns/paper/*.yaml``), and builds one row per setting and model variant: the paper's
AOR, ricecal's seed mean and spread, jams and taps, the difference. A run without a result
is a ``not run`` row, never a number, so a partial campaign gives an honest table. The trend
along Table 6 is judged in :mod:`ricecal.paper.trend`.

Pure functions build the tables; :func:`write_outputs` writes CSV, markdown and a plot
(:mod:`ricecal.paper.plot`).
"""

from __future__ import annotations

import logging
import math
import tempfile
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd

from ricecal.errors import InputError, RicecalError
from ricecal.model.design import Design
from ricecal.paper.archive import FROM_STORE, fill_from_archive, load_archive
from ricecal.paper.settings import (_TOL, NO_CAMPAIGN, NOT_RUN, PAPER_FILL_MASS_G, PAPER_RIG,  # noqa: F401
                                    PAPER_SPHERES, PAPER_VARIANT, PHYSICAL_AOR_DEG, REFERENCE_DT_FRACTION,
                                    REFERENCE_ROLLING, VARIETIES, VERIFICATION_AOR_DEG, VERIFICATION_POINT,
                                    paper_settings, paper_table6, variant_of)
from ricecal.paper.table import (MEASUREMENTS, compare_table, measurement_effects, pooled_seed_sd,  # noqa: F401
                                 reference_variant, scatter_comparison, variant_effects)

log = logging.getLogger(__name__)


_RESULT_COLS = ("aor_deg", "aor_left_deg", "aor_right_deg", "aor_azimuthal_deg", "aor_photo_deg", "taps",
                "wall_time_s", "pile_height_mm")


def photo_aor(run_dir: Path, window=(0.2, 0.8), mm_per_px: float = 0.125) -> float:
    """AOR of a finished run measured as a photograph of it would be, deg.

    The settled particles are rendered as the orthographic front camera of a recording sees
    them (:func:`ricecal.diagnose.simrun.pile_profile`, ``via="photo"``) and the same flank fit is
    applied: the measurement the paper made, against the particle envelope of ``aor_deg``.
    ``nan`` (with a warning) when the run directory cannot be measured.
    """
    from ricecal.measure.profile import fit_flanks
    from ricecal.diagnose.simrun import load_finished_run, pile_profile

    try:
        return float(fit_flanks(pile_profile(load_finished_run(run_dir), "photo", mm_per_px), window).aor_deg)
    except RicecalError as err:
        log.warning("%s: no photo-like AOR: %s", run_dir, err)
        return math.nan


def collect_runs(design: Design) -> pd.DataFrame:
    """One row per state point of a design with its stored result, or ``not run``.

    Reads only the design's run store (``output:``); runs nothing. Rows come from
    :func:`ricecal.sim.runner.results_table`, plus ``design``, ``variety``, ``variant``,
    ``rolling_model``, ``spheres_per_grain`` and ``held_at_means`` (the seven other
    factors at the Table 3 means).

    Raises
    ------
    ricecal.errors.ResultError
        If a run directory's statepoint does not match its hash (as ``ricecal run`` does).
    """
    from ricecal.sim.deck import prepare
    from ricecal.model.factors import Factors
    from ricecal.sim.runner import RunRecord, results_table
    from ricecal.sim.statepoint import statepoints
    from ricecal.sim.store import RunStore

    store = RunStore(design.output_dir)
    variant = variant_of(design)
    means = Factors().to_dict()
    with tempfile.TemporaryDirectory(prefix="ricecal-compare-") as tmp:  # meshes only fingerprinted here
        records = []
        for sp in statepoints(design):
            prep = prepare(sp, Path(tmp))
            records.append(RunRecord(prep, store.run_dir(prep.hash), store.load_result(prep.hash)))
    df = results_table(records)
    df["aor_photo_deg"] = [photo_aor(r.run_dir, design.post.window) if (r.result or {}).get("status") == "ok"
                           else math.nan for r in records]
    df["status"] = df["status"].replace({"missing": NOT_RUN})
    df["result_source"] = np.where(df["status"] != NOT_RUN, FROM_STORE, "")
    for col in _RESULT_COLS:
        if col not in df:
            df[col] = math.nan
    held_keys = [k for k in means if k not in ("friction_rr", "rolling_rr")]
    held = [all(abs(r.prepared.statepoint.factors.to_dict()[k] - means[k]) <= _TOL for k in held_keys)
            for r in records]
    df.insert(0, "design", design.name)
    df.insert(1, "variety", design.sample.label)
    df.insert(2, "variant", variant)
    df["rolling_model"] = design.contact.rolling_friction
    df["spheres_per_grain"] = design.sample.spheres_per_grain
    df["held_at_means"] = held
    n_done = int((df["status"] != NOT_RUN).sum())
    log.info("%s: %d of %d runs have a result in %s", design.name, n_done, len(df), design.output_dir)
    return df


def collect(design_paths: Sequence[str | Path]) -> pd.DataFrame:
    """:func:`collect_runs` of every design file, concatenated (same columns)."""
    from ricecal.model.design import load_design

    if not design_paths:
        raise InputError("paper-compare: give at least one campaign file (e.g. campaigns/paper/*.yaml)")
    frames = [collect_runs(load_design(p)) for p in design_paths]
    return pd.concat(frames, ignore_index=True, sort=False)


def paper_compare(design_paths: Sequence[str | Path], out_dir: str | Path,
                  archive: str | Path | None = None) -> dict[str, Any]:
    """Collect, compare, check the trend and write the outputs; what the CLI runs.

    Parameters
    ----------
    design_paths : sequence of str or Path
        Campaign files (``campaigns/paper/*.yaml``).
    out_dir : str or Path
        Folder for the outputs (:func:`ricecal.paper.plot.write_outputs`).
    archive : str or Path, optional
        A ``runs.csv`` of earlier runs: its records fill the state points the run store has no
        result for (:mod:`ricecal.paper.archive`; read before ``out_dir``'s is rewritten).

    Returns
    -------
    dict
        ``table`` and ``trend`` (DataFrames), ``runs`` (per run), ``files`` (written paths).
    """
    from ricecal.paper.plot import write_outputs
    from ricecal.paper.trend import trend_table

    runs = collect(design_paths)
    if archive is not None:
        runs = fill_from_archive(runs, load_archive(archive))
    table = compare_table(runs)
    trend = trend_table(table)
    files = write_outputs(table, trend, runs, Path(out_dir))
    return {"table": table, "trend": trend, "runs": runs, "files": files}
