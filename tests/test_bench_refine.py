"""``ricecal bench-refine``: the chain's verification and refinement on a known response (no LIGGGHTS)."""

from __future__ import annotations

import pytest

from ricecal.calibrate.bench_refine import compare_refinement, hwr_like_aor, one_campaign, refinement_text
from ricecal.errors import InputError


def test_the_response_puts_the_target_at_the_box_centre_and_the_bump_at_the_answer():
    assert float(hwr_like_aor(0.55, 0.03)) == pytest.approx(32.38, abs=0.005)
    assert float(hwr_like_aor(0.55, 0.035, bump=1.5) - hwr_like_aor(0.55, 0.035)) == pytest.approx(1.5)
    assert float(hwr_like_aor(0.55, 0.015, bump=1.5) - hwr_like_aor(0.55, 0.015)) < 0.05


def test_one_campaign_is_one_realisation_of_the_chain_and_its_runs_add_up():
    a, b = one_campaign(3), one_campaign(3)
    assert a == b                                                   # the noise is the realisation's own
    for r in range(6):
        c = one_campaign(r, refine=2)
        assert c["runs"] == 13 + 5 * (1 + c["rounds"]) or c["cause"] == "surface"
        assert 0 <= c["rounds"] <= 2
        assert c["met"] == (abs(c["error_pct"]) <= 3.0)
        assert c["rounds"] == 0 or not c["met_verification"]       # rounds only after a miss
        plain = one_campaign(r, refine=0)
        assert plain["rounds"] == 0 and plain["met"] == plain["met_verification"] == c["met_verification"]


def test_the_calibration_interval_is_checked_against_the_response_s_own_solution():
    from ricecal.calibrate.bench_refine import true_rolling_rr

    assert float(hwr_like_aor(0.55, true_rolling_rr(0.55))) == pytest.approx(32.38, abs=1e-9)
    assert true_rolling_rr(0.55) == pytest.approx(0.03, abs=0.002)
    t = compare_refinement(40, 1.6, refine=0, replicates=5, bumps=(0.0,))
    ok = t.dropna(subset=["interval_width"])
    assert len(ok) >= 38 and (ok["interval_width"] > 0).all() and (ok["interval_width"] <= 0.03 + 1e-9).all()
    assert ok["interval_covers"].mean() >= 0.85          # 95 % over 300 campaigns (docs/measurements.md)


def test_refinement_recovers_most_misses_of_a_surface_that_is_off_at_the_answer():
    t = compare_refinement(30, 1.6, refine=2, replicates=5, bumps=(1.5,))
    assert t["met_verification"].mean() < 0.75                      # the bump makes the verification miss often
    assert t["met"].mean() >= t["met_verification"].mean() + 0.25   # measured 55 % -> 95 % over 40
    text = refinement_text(t, 1.6, 2, 5)
    assert "30 campaigns a row" in text and "1.50" in text
    with pytest.raises(InputError, match="--refine 0..5"):
        compare_refinement(2, refine=9)
