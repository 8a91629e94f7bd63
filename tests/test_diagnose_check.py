"""Check recordings of ``ricecal diagnose --check``: the same-rice rule and the verdict they give.

The simulations behind a check are the normal runner's (covered by tests/test_diagnose_run.py);
here the pure parts, on recordings written from synthetic photos.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
import yaml

from ricecal.diagnose.attribution import Verdict, residuals
from ricecal.diagnose.checks import Check, judge, on_rig_of, same_rice
from ricecal.errors import ConfigError


def _recording(folder, fill_g=4.9, length_mm=6.83, outlet_height_mm=20):
    import cv2

    from ricecal.measure.recording import load_recording
    from ricecal.measure.synthphoto import synth_pile_photo

    (folder / "photos").mkdir(parents=True)
    for i, ang in enumerate((20.0, 22.0)):
        img, _ = synth_pile_photo(ang, seed=i, noise_sigma=4)
        cv2.imwrite(str(folder / f"photos/r{i}.png"), img)
    doc = {"sample": "HWR", "grain": {"length_mm": length_mm, "width_mm": 1.98, "thickness_mm": 1.70},
           "fill_mass_g": fill_g, "rig": {"outlet_diameter_mm": 15, "tube_length_mm": 10,
                                          "outlet_height_mm": outlet_height_mm},
           "camera": {"mm_per_px": 0.125}, "photos": ["photos/r0.png", "photos/r1.png"]}
    (folder / "recording.yaml").write_text(yaml.safe_dump(doc))
    return load_recording(folder)


def test_a_check_recording_must_be_the_same_rice(tmp_path):
    rec = _recording(tmp_path / "a")
    same_rice(rec, _recording(tmp_path / "b", fill_g=7.5, length_mm=6.85))          # 0.3 %: the same rice
    with pytest.raises(ConfigError) as e:
        same_rice(rec, _recording(tmp_path / "c", length_mm=5.9))
    assert "grain.length_mm" in str(e.value) and "c/recording.yaml" in str(e.value)


def test_the_check_design_keeps_the_physics_and_takes_the_rig(tmp_path):
    from conftest import CAMPAIGNS
    from ricecal.diagnose.candidates import CATALOGUE
    from ricecal.model.design import load_design

    chk = _recording(tmp_path / "b", fill_g=7.5, outlet_height_mm=35)
    d = CATALOGUE["cohesion"].apply(load_design(CAMPAIGNS / "diagnose" / "design.yaml"), 9000.0)
    c = on_rig_of(d, chk)
    assert c.fill_mass_g == 7.5 and c.rig.outlet_height_mm == 35
    assert c.contact == d.contact and c.factors == d.factors and c.sample == d.sample


def _check(rec, chi2_base, chi2_after):
    items = ["aor_deg"]
    t = pd.DataFrame({"kind": ["scalar"], "r": [math.nan], "mean": [20.0], "sd": [1.0], "n": [3],
                      "floor": [0.1]}, index=items)
    frame = residuals(t, t, pd.Series(1.0, index=items))
    return Check(rec, frame, frame if math.isfinite(chi2_after) else None, chi2_base, chi2_after, 1)


def test_a_name_is_withdrawn_when_the_check_recording_is_not_predicted_better(tmp_path):
    rec = _recording(tmp_path / "chk", fill_g=7.5)
    named = Verdict("named", "cohesion", "missing physics: cohesion — the recalibrated model removes 66 %")
    v = judge(named, [_check(rec, 80.0, 30.0)])
    assert v.kind == "named" and v.candidate == "cohesion" and "chi2 80.0 -> 30.0" in v.text
    assert "7.5 g" in v.text
    v = judge(named, [_check(rec, 80.0, 95.0)])
    assert v.kind == "unconfirmed" and v.candidate is None and "does not predict the check recording chk" in v.text
    none = Verdict("none", None, "no missing physics detected: the calibrated base model matches every fitted "
                   "observable within noise")
    v = judge(none, [_check(rec, 1.5, math.nan)])                  # p 0.22: the check agrees
    assert v.kind == "none" and v.text.endswith("chi2 1.5 on 1")
    v = judge(none, [_check(rec, 12.0, math.nan)])                 # p 5e-4: the check is not predicted
    assert v.kind == "unexplained" and v.candidate is None
    assert "but not the check recording(s) chk (chi2 12.0 on 1, p 0.00053)" in v.text
    assert judge(none, [_check(rec, 12.0, math.nan)], alpha=1e-4).kind == "none"
    assert judge(named, []) is named


class _Tables:
    """Stands in for diagnose.Simulator in the pure tie-break rule: returns given item tables (no engine)."""

    def __init__(self, shifts: dict[str, float], rec_table):
        self.shifts, self.rec = shifts, rec_table

    def points(self, named, keys):
        from types import SimpleNamespace

        out = {}
        for label, _ in named:
            t = self.rec.copy()
            scale = np.maximum(t["sd"].fillna(0.0), t["floor"])          # each item's one-repeat scatter
            t["mean"] = t["mean"] + self.shifts[label.removeprefix("check-")] * scale
            out[label] = SimpleNamespace(table=t, error="")
        return out


def test_the_check_recording_breaks_a_tie_only_by_more_than_the_noise(tmp_path):
    from conftest import CAMPAIGNS
    from ricecal.model.design import load_design
    from ricecal.diagnose.checks import break_tie, load_checks

    rec0 = _recording(tmp_path / "rec")
    (chk,) = load_checks(rec0, [_recording(tmp_path / "chk", fill_g=7.5)])
    rec = chk.table
    d = load_design(CAMPAIGNS / "diagnose" / "design.yaml")
    designs = {"a": d, "b": d}
    # a hits the check recording, b is off by 3 sd on every item: told apart
    winner, txt = break_tie([chk], designs, lambda _: _Tables({"a": 0.0, "b": 3.0}, rec), 2.0)
    assert winner == "a" and "a chosen over b" in txt and "chk" in txt
    # both within a fraction of the noise: still a tie
    winner, txt = break_tie([chk], designs, lambda _: _Tables({"a": 0.0, "b": 0.3}, rec), 2.0)
    assert winner is None and "do not tell them apart either" in txt
