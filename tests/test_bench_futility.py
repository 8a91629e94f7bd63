"""``ricecal bench-futility``: a verification that adds seeds, with and without its futility rule (no LIGGGHTS)."""

from __future__ import annotations

import numpy as np
import pytest

from ricecal.calibrate.bench_futility import compare_futility, futility_summary, futility_text, one_round
from ricecal.errors import InputError


def test_one_round_adds_seeds_as_the_chain_does():
    target = 33.46
    calm = np.full(15, target) + np.array([0.3, -0.3, 0.2, -0.2, 0.1] * 3)   # on the target, little scatter
    assert one_round(calm, target, 5, 15, 0.05) == {"runs": 5, "settled": True, "mean": pytest.approx(target + 0.02),
                                                      "inside": True}
    edge = target * 0.97 + np.array([1.1, -1.3, 0.2, 0.9, -0.8, 0.4, -0.2, 0.6, -0.5, 0.3, -1.0, 0.7, 0.1, -0.4, 0.5])
    full = one_round(edge, target, 5, 15, 0.0)      # futility 0: up to max_replicates while unsettled
    assert full["runs"] == 15 and not full["settled"] and full["inside"] is None
    short = one_round(edge, target, 5, 15, 0.05)    # on the edge: it stops early, odd counts only (5 + 2k)
    assert 5 <= short["runs"] < 15 and short["runs"] % 2 == 1 and not short["settled"]


def test_the_rule_saves_runs_near_an_edge_and_loses_few_verdicts():
    table = compare_futility((-2.5, 0.0), realisations=150, futility=(0.0, 0.05))
    assert len(table) == 2 * 150 * 2
    s = futility_summary(table).set_index(["true_error_pct", "futility"])
    assert (s.xs(0.0, level="futility")["lost"] == 0).all() and (s.xs(0.0, level="futility")["runs_ratio"] == 1).all()
    assert s.at[(-2.5, 0.05), "runs_ratio"] < 0.85       # near the edge: a quarter of the runs or more saved
    assert s.at[(-2.5, 0.05), "lost"] < 0.03 and s.at[(0.0, 0.05), "lost"] < 0.05
    assert s.at[(0.0, 0.05), "settled"] > 0.75            # on the target most rounds still settle
    text = futility_text(futility_summary(table), 1.04, 5, 15, 150)
    assert "futility 0.05" in text and "-2.5%" in text


def test_bad_arguments_are_refused():
    with pytest.raises(InputError):
        compare_futility(realisations=0)
    with pytest.raises(InputError):
        compare_futility(futility=(0.0, 0.7))
