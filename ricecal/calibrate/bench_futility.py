"""What stopping early costs and saves: a verification that adds seeds, with and without its futility rule.

A benchmark of the verification stage alone as the chain runs it with ``max_replicates``: at a
point whose true AOR lies ``true_error_pct`` from the target, one run scatters by ``noise_sd``
between seeds (Gaussian); the round runs ``replicates`` seeds, then adds them two at a time
(:data:`~ricecal.calibrate.spec.ADD_REPLICATES`) while :func:`~ricecal.calibrate.plan.keep_adding`
says so, up to ``max_replicates``. Each realisation draws its 15 runs once, and every rule reads
the same draws in the same order (common random numbers), so the rules differ only in where
they stop. The chain's own functions decide; no LIGGGHTS runs (about a minute for 24 000
rounds).

Per rule it counts the runs a round takes, how often its interval settles (on one side of each
edge of ±3 %), how often a settled interval says the wrong thing (inside while the truth lies
outside, or the reverse), and how often the futility rule gives up on a round that, run to
``max_replicates``, would have settled.

``ricecal bench-futility`` prints :func:`futility_text` of :func:`compare_futility`.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pandas as pd

from ricecal.calibrate.plan import keep_adding, settled
from ricecal.calibrate.spec import ADD_REPLICATES, parse_campaign
from ricecal.errors import InputError

#: The DWR physical AOR (deg): the target of the multi-view verification whose rounds this mirrors.
TARGET_DEG = 33.46
#: One multi-view DWR run's seed scatter (deg): the 15 seeds of its first verification.
NOISE_SD = 1.04


@lru_cache(maxsize=None)
def _spec(target: float, replicates: int, max_replicates: int, futility: float):
    return parse_campaign({"target_aor_deg": target, "verification": {
        "replicates": replicates, "max_replicates": max_replicates, "futility": futility}}, "bench-futility")


def one_round(runs: np.ndarray, target: float, replicates: int, max_replicates: int, futility: float) -> dict:
    """One verification round on the drawn ``runs`` (deg, at least ``max_replicates``), as the chain adds seeds.

    Returns
    -------
    dict
        ``runs`` (taken), ``settled``, ``inside`` (the settled interval lies inside ±3 %; None if
        unsettled), ``mean`` (deg).
    """
    spec = _spec(float(target), int(replicates), int(max_replicates), float(futility))
    n = replicates
    while keep_adding(runs[:n], spec, max_replicates - n):
        n = min(max_replicates, n + ADD_REPLICATES)
    done = settled(runs[:n], target)
    mean = float(np.mean(runs[:n]))
    return {"runs": n, "settled": done, "mean": mean,
            "inside": bool(abs(mean - target) <= 0.03 * target) if done else None}


def compare_futility(true_errors_pct=(-4.0, -3.5, -2.5, -2.0, -1.0, 0.0), noise_sd: float = NOISE_SD,
                     replicates: int = 5, max_replicates: int = 15, futility=(0.0, 0.05), realisations: int = 2000,
                     target: float = TARGET_DEG, seed: int = 1) -> pd.DataFrame:
    """:func:`one_round` for each true error, realisation and rule: one row per round.

    Columns ``true_error_pct``, ``realisation``, ``futility``, ``runs``, ``settled``, ``inside``,
    ``mean``, and ``truly_inside`` (the true AOR within ±3 %).
    """
    if realisations < 1 or not noise_sd > 0 or replicates < 2 or max_replicates < replicates:
        raise InputError("bench-futility needs --realisations >= 1, --noise-sd > 0 (deg), --replicates >= 2 "
                         "and --max-replicates >= --replicates")
    if any(not 0 <= f <= 0.5 for f in futility):
        raise InputError("bench-futility: each --futility lies in [0, 0.5]")
    rng = np.random.default_rng(seed)
    rows = []
    for e in true_errors_pct:
        true = target * (1 + e / 100)
        draws = true + rng.normal(0.0, noise_sd, (realisations, max_replicates))
        for r in range(realisations):
            for f in futility:
                rows.append({"true_error_pct": e, "realisation": r, "futility": f,
                             "truly_inside": abs(e) <= 3.0,
                             **one_round(draws[r], target, replicates, max_replicates, f)})
    return pd.DataFrame(rows)


def futility_summary(table: pd.DataFrame) -> pd.DataFrame:
    """Per true error and rule: mean runs, settled share, wrong-settled share, and, for each rule
    beside the first, the share of rounds it left unsettled that the first rule settled."""
    out = []
    base_f = table["futility"].min()
    for (e, f), g in table.groupby(["true_error_pct", "futility"], sort=True):
        base = table[(table["true_error_pct"] == e) & (table["futility"] == base_f)].set_index("realisation")
        g = g.set_index("realisation")
        wrong = g["settled"] & (g["inside"] != g["truly_inside"])
        lost = base["settled"] & ~g["settled"]
        out.append({"true_error_pct": e, "futility": f, "runs_mean": g["runs"].mean(),
                    "runs_ratio": g["runs"].mean() / base["runs"].mean(),
                    "settled": g["settled"].mean(), "wrong_settled": wrong.mean(), "lost": lost.mean()})
    return pd.DataFrame(out)


def futility_text(summary: pd.DataFrame, noise_sd: float, replicates: int, max_replicates: int, realisations: int,
                  target: float = TARGET_DEG) -> str:
    """The summary as a table: one line per true error, the rules side by side."""
    rules = sorted(summary["futility"].unique())
    head = (f"{realisations} rounds a row; one run's seed scatter {noise_sd:g} deg; {replicates} seeds, then "
            f"{ADD_REPLICATES} at a time up to {max_replicates}; target {target:g} deg (3 % = {0.03 * target:.2f} deg); "
            f"the same draws for every rule")
    cols = "  ".join(f"{'futility ' + format(f, 'g'):>34}" for f in rules)
    sub = "  ".join(f"{'runs':>6} {'settled':>8} {'wrong':>6} {'lost':>6} {'ratio':>5}" for _ in rules)
    lines = [head, "settled: the interval on one side of each edge; wrong: settled on the wrong side of the truth; "
             "lost: settled by the first rule, not by this one; ratio: runs against the first rule's",
             f"{'true error':>10}  {cols}", f"{'':>10}  {sub}"]
    for e, g in summary.groupby("true_error_pct", sort=True):
        g = g.set_index("futility")
        cells = "  ".join(f"{g.at[f, 'runs_mean']:>6.1f} {g.at[f, 'settled']:>8.0%} {g.at[f, 'wrong_settled']:>6.1%} "
                          f"{g.at[f, 'lost']:>6.1%} {g.at[f, 'runs_ratio']:>5.2f}" for f in rules)
        lines.append(f"{e:>+9.1f}%  {cells}")
    return "\n".join(lines)
