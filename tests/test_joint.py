"""Several targets solved jointly (ricecal.calibrate.joint) and campaign.targets (ricecal.calibrate.targets)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from ricecal.calibrate.analysis import fit_ccd
from ricecal.calibrate.doe import central_composite
from ricecal.calibrate.joint import Target, joint_solve, surfaces, target_verdicts
from ricecal.calibrate.spec import parse_campaign
from ricecal.errors import ConfigError, InputError

LEVELS = {"friction_rr": (0.45, 0.55), "rolling_rr": (0.0, 0.03)}
TRUTH = {"friction_rr": 0.52, "rolling_rr": 0.012}


def _ccd(noise: float = 0.05, centre: int = 5) -> pd.DataFrame:
    """A CCD on LEVELS with an AOR that both factors raise and a rate that friction_rr alone lowers."""
    df = central_composite(LEVELS, 0.5, "circumscribed", centre)
    rng = np.random.default_rng(7)
    df["aor_deg"] = 10 + 40 * df["friction_rr"] + 200 * df["rolling_rr"] + noise * rng.standard_normal(len(df))
    df["discharge_rate_g_s"] = 30 - 20 * df["friction_rr"] + noise * rng.standard_normal(len(df))
    df["pile_height_mm"] = 15 + 10 * df["friction_rr"] + 300 * df["rolling_rr"] ** 2 + noise * rng.standard_normal(len(df))
    return df


def _truth_value(response: str) -> float:
    f, r = TRUTH["friction_rr"], TRUTH["rolling_rr"]
    return {"aor_deg": 10 + 40 * f + 200 * r, "discharge_rate_g_s": 30 - 20 * f}[response]


def test_the_aor_alone_leaves_a_band_and_the_rate_closes_it_around_the_truth():
    df = _ccd()
    fits = surfaces(df, ["X5", "X6"], ["aor_deg", "discharge_rate_g_s"])
    aor = Target("aor_deg", _truth_value("aor_deg"), 0.05)
    rate = Target("discharge_rate_g_s", _truth_value("discharge_rate_g_s"), 0.05)
    alone = joint_solve(fits, [aor])
    both = joint_solve(fits, [aor, rate])
    # one target, two factors: the solution is somewhere on its curve, the region a band across the box
    assert alone.predicted["aor_deg"]["mean"] == pytest.approx(aor.value, abs=0.01)
    assert alone.consistency_p is None
    assert alone.intervals["rolling_rr"]["width_share"] > 0.5
    # with the rate both factors are pinned, at the truth, inside a bounded region
    for k, v in TRUTH.items():
        iv = both.intervals[k]
        assert both.natural[k] == pytest.approx(v, abs=0.02 * (LEVELS[k][1] - LEVELS[k][0]))
        assert iv["low"] < v < iv["high"] and not iv["low_open"] and not iv["high_open"]
        assert iv["width_share"] < alone.intervals[k]["width_share"]
    assert both.inside({"X5": both.coded["X5"], "X6": both.coded["X6"]})
    assert not both.inside({"X5": -1.0, "X6": 1.0})
    assert "discharge rate" in both.to_text()


def test_a_third_target_the_point_cannot_meet_shows_in_the_consistency():
    fits = surfaces(_ccd(), ["X5", "X6"], ["aor_deg", "discharge_rate_g_s", "pile_height_mm"])
    aor = Target("aor_deg", _truth_value("aor_deg"), 0.05)
    rate = Target("discharge_rate_g_s", _truth_value("discharge_rate_g_s"), 0.05)
    h = 15 + 10 * TRUTH["friction_rr"] + 300 * TRUTH["rolling_rr"] ** 2
    good = joint_solve(fits, [aor, rate, Target("pile_height_mm", h, 0.05)])
    bad = joint_solve(fits, [aor, rate, Target("pile_height_mm", h + 3.0, 0.05)])
    assert good.consistency_p > 0.05 and bad.consistency_p < 1e-6
    assert abs(bad.predicted["pile_height_mm"]["z"]) > 3


def test_joint_solve_refuses_what_it_cannot_solve():
    fits = surfaces(_ccd(), ["X5", "X6"], ["aor_deg"])
    with pytest.raises(InputError, match="no target"):
        joint_solve(fits, [])
    with pytest.raises(InputError, match="no surface for discharge_rate_g_s"):
        joint_solve(fits, [Target("discharge_rate_g_s", 20.0, 0.1)])
    with pytest.raises(InputError, match="named twice"):
        joint_solve(fits, [Target("aor_deg", 30.0, 0.1), Target("aor_deg", 31.0, 0.1)])
    with pytest.raises(InputError, match="CCD runs hold no 'pile_height_mm'"):
        surfaces(_ccd().drop(columns="pile_height_mm"), ["X5", "X6"], ["pile_height_mm"])
    with pytest.raises(InputError, match="uncertainty > 0"):
        Target("aor_deg", 30.0, 0.0)
    with pytest.raises(InputError, match="not a response"):
        Target("colour", 1.0, 0.1)


def test_a_target_from_repeats_is_their_mean_and_its_standard_error():
    t = Target.from_repeats("discharge_rate_g_s", [15.0, 16.0, 17.0], source="lab")
    assert (t.value, t.sd, t.repeats) == (16.0, 1.0, 3)
    assert t.uncertainty == pytest.approx(1 / math.sqrt(3))
    with pytest.raises(InputError, match="two or more"):
        Target.from_repeats("aor_deg", [32.0])


def test_verdicts_meet_a_target_within_both_uncertainties_and_miss_one_outside():
    runs = pd.DataFrame({"aor_deg": [32.0, 32.4, 32.2], "discharge_rate_g_s": [15.0, 15.2, 15.1]})
    v = target_verdicts([Target("aor_deg", 32.3, 0.2), Target("discharge_rate_g_s", 16.0, 0.1)], runs)
    assert [x["met"] for x in v] == [True, False]
    assert v[0]["mean"] == pytest.approx(32.2) and v[0]["n"] == 3
    assert v[1]["z"] == pytest.approx((15.1 - 16.0) / math.hypot(0.1, 0.1 / math.sqrt(3)))


# ---------------------------------------------------------------- campaign.targets
def test_targets_parse_the_aor_first_against_the_campaign_response():
    spec = parse_campaign({"targets": {"discharge_rate_g_s": {"value": 15.9, "sd": 0.9, "repeats": 3},
                                       "aor_deg": {"value": 32.38, "uncertainty": 0.5}}})
    assert spec.joint and spec.target == 32.38
    assert [t.response for t in spec.targets] == ["aor_multiview_deg", "discharge_rate_g_s"]
    assert spec.targets[1].uncertainty == pytest.approx(0.9 / math.sqrt(3))
    front = parse_campaign({"response": "aor_deg", "targets": {"aor_deg": {"value": 30.0, "uncertainty": 0.5}}})
    assert not front.joint and front.targets[0].response == "aor_deg"      # one target: today's chain


@pytest.mark.parametrize("targets, extra, key", [
    ({"discharge_rate_g_s": {"value": 15.9, "uncertainty": 0.5}}, {}, "campaign.targets.aor_deg"),
    ({"aor_deg": {"value": 32.0}}, {}, "campaign.targets.aor_deg"),
    ({"aor_deg": "recording"}, {}, "campaign.targets.aor_deg"),
    ({"aor_deg": {"value": 32.0, "uncertainty": 0.5, "sd": 1.0}}, {}, "campaign.targets.aor_deg"),
    ({"aor_deg": {"value": 32.0, "uncertainty": 0.5}, "colour": {}}, {}, "campaign.targets.colour"),
    ({"aor_deg": {"value": 32.0, "uncertainty": 0.5}}, {"target_aor_deg": 33.0}, "campaign.target_aor_deg"),
    ({"aor_deg": {"value": 32.0, "uncertainty": 0.5}, "pile_height_mm": {"value": 20.0, "uncertainty": 0.3}},
     {"strategy": "both", "adaptive": {}}, "campaign.strategy"),
    ({"aor_deg": {"value": 32.0, "uncertainty": 0.5}, "pile_height_mm": {"value": 20.0, "uncertainty": 0.3}},
     {"verification": {"refine": 1}}, "campaign.verification.refine"),
    ({"aor_deg": "recording", "recording": "no-such-folder"}, {}, "campaign.targets.recording"),
])
def test_bad_targets_name_their_key(targets, extra, key):
    with pytest.raises(ConfigError) as err:
        parse_campaign({"targets": targets, **extra})
    assert err.value.key == key


def _recording(folder, angles=(30.0, 33.0, 31.5), rates=(15.0, 16.0, 17.0), gate=None):
    """A lab recording: synthetic photographs of cones at ``angles`` and balance curves at ``rates``."""
    import cv2
    import yaml

    from ricecal.measure.synthphoto import synth_pile_photo

    (folder / "photos").mkdir(parents=True)
    (folder / "discharge").mkdir()
    for i, (ang, rate) in enumerate(zip(angles, rates)):
        img, _ = synth_pile_photo(ang, seed=i, noise_sigma=4)
        cv2.imwrite(str(folder / f"photos/r{i}.png"), img)
        t = np.linspace(0.0, 4.0, 401)
        mass = np.clip(rate * (t - 0.2), 0.0, 40.0)
        pd.DataFrame({"t_s": t, "mass_g": mass}).to_csv(folder / f"discharge/r{i}.csv", index=False)
    doc = {"sample": "HWR", "grain": {"length_mm": 6.83, "width_mm": 1.98, "thickness_mm": 1.70},
           "fill_mass_g": 40.0, "rig": {"outlet_diameter_mm": 15, "tube_length_mm": 50, "outlet_height_mm": 50},
           "camera": {"mm_per_px": 0.25}, "photos": [f"photos/r{i}.png" for i in range(len(angles))],
           "discharge": [f"discharge/r{i}.csv" for i in range(len(angles))], **({"gate": gate} if gate else {})}
    (folder / "recording.yaml").write_text(yaml.safe_dump(doc))
    return folder


def test_a_recording_gives_each_repeat_and_the_targets_their_mean_and_standard_error(tmp_path):
    from ricecal.measure.repeats import recording_repeats

    rec = _recording(tmp_path / "rec")
    rows = recording_repeats(rec)
    assert len(rows) == 3 and not rows.attrs["gate_known"]
    assert rows["aor_deg"].to_numpy() == pytest.approx([30.0, 33.0, 31.5], abs=0.6)    # the photographs' cones
    assert rows["discharge_rate_g_s"].to_numpy() == pytest.approx([15.0, 16.0, 17.0], rel=0.02)
    design = tmp_path / "design.yaml"          # the recording named relative to the design file
    spec = parse_campaign({"targets": {"recording": "rec", "aor_deg": "recording", "discharge_rate_g_s": "recording"}},
                          str(design))
    aor, rate = spec.targets
    assert spec.target == pytest.approx(rows["aor_deg"].mean()) and aor.repeats == 3
    assert aor.uncertainty == pytest.approx(rows["aor_deg"].std(ddof=1) / math.sqrt(3))
    assert rate.value == pytest.approx(rows["discharge_rate_g_s"].mean()) and rate.source == str(tmp_path / "rec")
    with pytest.raises(ConfigError) as err:    # its gate unknown: no start or end time
        parse_campaign({"targets": {"recording": "rec", "aor_deg": "recording", "discharge_end_s": "recording"}},
                       str(design))
    assert err.value.key == "campaign.targets.discharge_end_s" and "gate" in str(err.value)


# ---------------------------------------------------------------- the concealed truth beside the answer
def _truth_case(response_rate: bool = True):
    from ricecal.calibrate.analysis import fit_ccd as _fit

    df = _ccd()
    fits = surfaces(df, ["X5", "X6"], ["aor_deg", "discharge_rate_g_s"])
    aor = Target("aor_deg", _truth_value("aor_deg"), 0.05)
    rate = Target("discharge_rate_g_s", _truth_value("discharge_rate_g_s"), 0.05)
    spec = parse_campaign({"response": "aor_deg", "target_aor_deg": aor.value,
                           "choose": {"closest_to": {"friction_rr": 0.45}, "solve_for": "rolling_rr"}})
    return fits, joint_solve(fits, [aor, rate]), spec, _fit


def test_the_truth_lies_in_the_joint_region_and_the_aor_alone_answers_elsewhere_on_its_curve():
    from ricecal.calibrate.truth import truth_beside, truth_lines

    fits, sol, spec, _ = _truth_case()
    chosen = {"natural": sol.natural, "coded": sol.coded}
    base = {"friction_rr": 0.5, "rolling_rr": 0.01, "density_kg_m3": 1450.0}
    t = truth_beside({**base, **TRUTH}, fits["aor_deg"], spec, chosen, base, joint=sol)
    assert t["in_box"] and t["inside_region"] and t["delta_chi2"] < t["threshold"] and not t["held"]
    for k, v in TRUTH.items():
        r = t["factors"][k]
        assert r["truth"] == v and r["low"] <= v <= r["high"] and r["inside_interval"]
        assert abs(r["error_box"]) < 0.03
    # the AOR alone, chosen nearest friction_rr 0.45 (the box's low edge), meets the AOR far from the truth
    ao = t["aor_only"]
    assert ao["reached"] and ao["natural"]["friction_rr"] == pytest.approx(0.45, abs=1e-6)
    assert ao["predicted"] == pytest.approx(_truth_value("aor_deg"), abs=1e-3)    # on the surface's curve
    assert 10 + 40 * ao["natural"]["friction_rr"] + 200 * ao["natural"]["rolling_rr"] == \
        pytest.approx(_truth_value("aor_deg"), abs=0.15)                         # and the true one's, near it
    assert t["factors"]["friction_rr"]["aor_only_error_box"] == pytest.approx(-0.7, abs=0.01)
    assert ao["distance_box"] > 5 * t["distance_box"]
    text = " ".join(truth_lines(t))
    assert "inside the joint region" in text and "the AOR alone" in text


def test_a_truth_off_the_answer_and_a_held_factor_it_differs_in_are_said():
    from ricecal.calibrate.truth import truth_beside, truth_lines

    fits, sol, spec, _ = _truth_case()
    far = {"friction_rr": 0.46, "rolling_rr": 0.028}     # inside the box, far from the region
    base = {"density_kg_m3": 1450.0}
    t = truth_beside({**far, "density_kg_m3": 1200.0}, fits["aor_deg"], spec,
                     {"natural": sol.natural, "coded": sol.coded}, base, joint=sol)
    assert t["in_box"] and not t["inside_region"] and t["delta_chi2"] > t["threshold"]
    assert not t["factors"]["rolling_rr"]["inside_interval"]
    assert t["held"] == {"density_kg_m3": {"truth": 1200.0, "held_at": 1450.0}}
    text = " ".join(truth_lines(t))
    assert "OUTSIDE the joint region" in text and "density_kg_m3 is held at 1450" in text
    outside = truth_beside({"friction_rr": 0.7, "rolling_rr": 0.01}, fits["aor_deg"], spec,
                           {"natural": sol.natural, "coded": sol.coded}, {}, joint=sol)
    assert not outside["in_box"] and not outside["inside_region"]
    assert "outside the CCD box" in " ".join(truth_lines(outside))
    with pytest.raises(KeyError, match="rolling_rr"):
        truth_beside({"friction_rr": 0.5}, fits["aor_deg"], spec, {"natural": sol.natural, "coded": sol.coded}, {})


def test_one_target_sets_the_truth_beside_the_solved_factors_calibration_interval():
    from ricecal.calibrate.plan import choose_point
    from ricecal.calibrate.truth import truth_beside

    fits, _, spec, _ = _truth_case()
    ch = choose_point(fits["aor_deg"], spec)
    ch.pop("curve")
    t = truth_beside(TRUTH, fits["aor_deg"], spec, ch, {})
    assert "inside_region" not in t
    assert "low" in t["factors"]["rolling_rr"] and "low" not in t["factors"]["friction_rr"]
    assert t["aor_only"]["natural"] == ch["natural"]
