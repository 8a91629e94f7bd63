"""The instrument term of diagnose: how far a photo and a silhouette of one pile disagree.

The committed table (ricecal/data/instrument.csv) must be what its generator gives on the
committed piles; residuals must carry it in quadrature (never shrinking with repeats) and say
which residuals it alone explains.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from ricecal.diagnose.attribution import chi2_gap, residuals
from ricecal.diagnose.instrument import CAMERAS, instrument_sd, instrument_table, load_instrument, reference_piles
from ricecal.diagnose.observables_text import summarise
from ricecal.diagnose.spec import parse_diagnose
from ricecal.errors import ConfigError


def test_committed_table_is_what_the_generator_measures():
    got = instrument_table(reference_piles())
    want = load_instrument()
    assert list(got.index) == list(want.index)
    np.testing.assert_allclose(got["sd"], want["sd"], rtol=1e-4, atol=1e-9)
    np.testing.assert_allclose(got["offset"], want["offset"], rtol=1e-4, atol=1e-9)
    assert (want["n"] == 2 * len(CAMERAS)).all()
    # a camera changes an AOR by tenths of a degree and a height by tenths of a mm, not by nothing
    assert 0.05 < want.loc["aor_deg", "sd"] < 2.0 and 0.02 < want.loc["pile_height_mm", "sd"] < 0.5
    assert instrument_sd("none") is None and instrument_sd().loc["aor_deg"] == want.loc["aor_deg", "sd"]


def _tables(n, toe_sim):
    items = ["aor_deg", "profile@0.90"]
    rec = pd.DataFrame({"kind": ["scalar", "profile"], "r": [np.nan, 0.9], "mean": [30.0, 1.0], "sd": [0.2, 0.01],
                        "n": [n, n], "floor": [0.05, 0.005]}, index=items)
    sim = rec.copy()
    sim["mean"] = [30.1, toe_sim]
    return rec, sim


def test_the_camera_term_adds_in_quadrature_and_does_not_shrink_with_repeats():
    cam = pd.Series({"aor_deg": 0.7, "profile@0.90": 0.2})
    for n in (3, 30):
        rec, sim = _tables(n, 1.3)
        sd = pd.Series({"aor_deg": 0.2, "profile@0.90": 0.01})
        plain, with_cam = residuals(rec, sim, sd), residuals(rec, sim, sd, instrument=cam)
        assert with_cam.loc["profile@0.90", "se"] == pytest.approx(np.hypot(plain.loc["profile@0.90", "se"], 0.2))
        assert with_cam.loc["profile@0.90", "se"] >= 0.2          # however many repeats
        assert abs(plain.loc["profile@0.90", "z"]) > 10 > abs(with_cam.loc["profile@0.90", "z"])
    text = summarise(with_cam.reset_index(drop=True).assign(observable=["aor_deg", "profile"]))
    assert "the profile at the toe differs as a camera would" in text
    gap, sd_gap = chi2_gap(with_cam, with_cam, ["aor_deg", "profile@0.90"])
    assert gap == 0.0 and sd_gap >= 0.0


def test_the_instrument_setting_is_validated():
    assert parse_diagnose(None, "d.yaml", 3).instrument == "measured"
    assert parse_diagnose({"instrument": "none"}, "d.yaml", 3).instrument == "none"
    with pytest.raises(ConfigError) as err:
        parse_diagnose({"instrument": "perfect"}, "d.yaml", 3)
    assert err.value.key == "diagnose.instrument"
