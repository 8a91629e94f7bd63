"""How often the CCD's box holds the target's true crossing of the path, by centre rule.

A benchmark of the steepest-ascent stage's choice (``campaign.steepest_ascent.centre``): a path of
``steps`` points, one run a step, whose true AOR rises by ``rise`` deg a step (and, for a
saturating path, stays flat from ``saturate`` steps past the target's crossing on, as the DWR path
did beyond rolling_rr 0.09), with one run's seed scatter ``sd`` (Gaussian). The true crossing is
drawn uniformly between the second and the second-to-last step. Each realisation is judged by
:func:`~ricecal.calibrate.analysis.steepest_ascent_bracket`, the chain's own function, under both
rules (:data:`~ricecal.calibrate.analysis.CENTRE_RULES`): does the CCD box (the centre step and its
neighbours) hold the true crossing, and is the centre the step nearest it. No LIGGGHTS run.

``ricecal bench-centre`` prints :func:`centre_text` of :func:`centre_summary` of :func:`compare_centres`.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ricecal.calibrate.analysis import CENTRE_RULES, steepest_ascent_bracket

log = logging.getLogger(__name__)

TARGET_DEG = 32.38


@dataclass(frozen=True)
class PathCase:
    """One kind of path: its name, AOR rise per step (deg), one run's seed scatter (deg), and the
    steps past the crossing from which it stays flat (None: it keeps rising)."""

    name: str
    rise: float
    sd: float
    saturate: float | None = None


#: The cases measured: the 40 g LIGGGHTS HWR path (least-squares rise of the committed path 1.1
#: deg a step; the three-seed means of the paper-comparison runs 1.5; one run's scatter 1.9 deg,
#: the screening's residual sd), the DWR path (5.5 deg a step to its plateau, scatter 1.5 deg),
#: and the paper's EDEM paths (about 2.5 deg a step, little scatter).
CASES = (PathCase("HWR-like, 1.1 deg a step", 1.1, 1.9), PathCase("HWR-like, 1.5 deg a step", 1.5, 1.9),
         PathCase("DWR-like, saturating", 5.5, 1.5, 0.7), PathCase("EDEM-like", 2.5, 0.5))


def path_aor(case: PathCase, crossing: float, steps: int, rng: np.random.Generator) -> np.ndarray:
    """One realisation of the path's AOR at steps 1..``steps`` (deg), its true crossing at ``crossing``."""
    x = np.arange(1, steps + 1, dtype=float)
    mu = TARGET_DEG + case.rise * (x - crossing)
    if case.saturate is not None:
        mu = np.minimum(mu, TARGET_DEG + case.rise * case.saturate)
    return mu + rng.normal(0.0, case.sd, steps)


def compare_centres(realisations: int = 2000, steps: int = 6, seed: int = 1,
                    cases: tuple[PathCase, ...] = CASES) -> pd.DataFrame:
    """One row per case, realisation and rule: the centre chosen, whether the box holds the truth.

    Parameters
    ----------
    realisations : int
        Paths drawn per case (the same paths for both rules).
    steps : int
        Path points (the paper's 6).
    seed : int
        Seed of the random generator.
    cases : tuple of PathCase
        The kinds of path (:data:`CASES`).

    Returns
    -------
    pandas.DataFrame
        Columns ``case``, ``realisation``, ``rule``, ``true_crossing`` (step), ``centre`` (step),
        ``box_holds`` (the CCD's low..high steps hold the true crossing), ``centre_nearest`` (the
        centre is the step nearest the true crossing).
    """
    rng = np.random.default_rng(seed)
    rows = []
    quiet = logging.getLogger("ricecal.calibrate.analysis")
    level, quiet.level = quiet.level, logging.ERROR      # "not bracketed" at a path end is expected here
    try:
        for case in cases:
            for r in range(realisations):
                true = float(rng.uniform(2.0, steps - 1.0))
                df = pd.DataFrame({"step": np.arange(1, steps + 1), "x": np.arange(1, steps + 1, dtype=float),
                                   "aor": path_aor(case, true, steps, rng)})
                nearest = int(np.clip(np.floor(true + 0.5), 1, steps))
                for rule in CENTRE_RULES:
                    b = steepest_ascent_bracket(df, TARGET_DEG, "aor", factors=["x"], rule=rule)
                    rows.append({"case": case.name, "realisation": r, "rule": rule, "true_crossing": true,
                                 "centre": b.best_step, "box_holds": b.low_step <= true <= b.high_step,
                                 "centre_nearest": b.best_step == nearest})
    finally:
        quiet.level = level
    return pd.DataFrame(rows)


def centre_summary(table: pd.DataFrame) -> pd.DataFrame:
    """Per case and rule (:func:`compare_centres`' rows): the share of paths whose CCD box holds
    the true crossing (``box_holds``), whose centre is the step nearest it (``centre_nearest``),
    and the paths drawn (``paths``)."""
    return (table.groupby(["case", "rule"], sort=False)
            .agg(box_holds=("box_holds", "mean"), centre_nearest=("centre_nearest", "mean"),
                 paths=("box_holds", "size")).reset_index())


def centre_text(summary: pd.DataFrame) -> str:
    """:func:`centre_summary` as the table ``ricecal bench-centre`` prints."""
    lines = [f"{'case':<28} {'rule':<12} {'box holds the crossing':>23} {'centre nearest':>15}  paths"]
    for r in summary.itertuples():
        lines.append(f"{r.case:<28} {r.rule:<12} {r.box_holds:>22.0%} {r.centre_nearest:>15.0%}  {r.paths}")
    return "\n".join(lines)
