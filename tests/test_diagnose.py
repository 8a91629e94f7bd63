"""The statistics of ``ricecal diagnose`` (ricecal.diagnose.attribution) on hand-made tables, and its schema (issue #5).

The engine-backed proof cases are in tests/test_diagnose_run.py; here the linear refit,
the ranking and the verdict are checked on problems whose answer is known exactly.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from conftest import DATA
from ricecal.diagnose.candidates import CATALOGUE
from ricecal.model.design import load_design
from ricecal.diagnose.attribution import (LinearModel, base_is_clean, calibration_points, chi2, chi2_gap, combined_se,
                                         confirm, fit_linear, own_scatter, item_table,
                                         pooled_sd, rank, refit, residuals, screen, signature, solve_calibration, words)
from ricecal.diagnose.spec import DiagnoseSpec, parse_diagnose
from ricecal.errors import ConfigError
from ricecal.diagnose.observables import build_observables
from ricecal.measure.profile import profile_from_particles, read_dump

ITEMS = ["aor_deg", "pile_height_mm", "base_radius_mm", "discharge_rate_g_s", "toe_share"]


def _table(means, sd=1.0, n=3, floor=0.0):
    return pd.DataFrame({"kind": "scalar", "r": math.nan, "mean": means, "sd": sd, "n": n, "floor": floor},
                        index=pd.Index(ITEMS, name="item"))


def _spec(**kw):
    base = dict(factors=(), responses=("aor_deg",), held_out=("profile",), candidates=())
    return DiagnoseSpec(**{**base, **kw})


def test_calibration_points_are_a_factorial_plus_centre():
    x = calibration_points(2)
    assert x.tolist() == [[-1, -1], [-1, 1], [1, -1], [1, 1], [0, 0]]


def test_linear_model_and_calibration_recover_a_known_plane():
    x = calibration_points(2)
    truth_a = np.array([30.0, 10.0, 25.0, 12.0, 0.1])
    truth_b = np.array([[4.0, 2.0], [1.0, 0.5], [-2.0, -1.0], [-3.0, 0.5], [0.0, 0.0]])
    tables = [_table(truth_a + truth_b @ row) for row in x]
    model = fit_linear(x, tables, ITEMS)
    assert np.allclose(model.intercept, truth_a) and np.allclose(model.slopes, truth_b)
    want = np.array([0.3, -0.4])
    rec = _table(truth_a + truth_b @ want)
    got = solve_calibration(model, rec, pd.Series(1.0, index=ITEMS), ["aor_deg", "discharge_rate_g_s"])
    assert got == pytest.approx(want, abs=1e-9)


def test_pooled_sd_weights_by_degrees_of_freedom():
    a, b = _table([0.0] * 5, sd=1.0, n=3), _table([0.0] * 5, sd=2.0, n=5)
    sd = pooled_sd([a, b])
    assert sd["aor_deg"] == pytest.approx(math.sqrt((2 * 1 + 4 * 4) / 6))


def test_residuals_z_and_words():
    rec, sim = _table([30.0, 10.0, 25.0, 12.0, 0.1]), _table([36.0, 10.2, 25.0, 12.0, 0.1])
    df = residuals(rec, sim, pd.Series(1.5, index=ITEMS))
    se = 1.5 * math.sqrt(2 / 3)
    assert df.loc["aor_deg", "z"] == pytest.approx(6.0 / se)
    assert df.loc["base_radius_mm", "z"] == 0.0
    assert words(df).startswith("the simulated AOR is 6.0° steeper")


def test_chi2_gap_sd_matches_the_scatter_of_repeated_experiments():
    """The analytic SD of chi2(b) - chi2(a) against a Monte Carlo of recordings and simulations."""
    rng = np.random.default_rng(3)
    sd1 = pd.Series(1.0, index=ITEMS)
    rec_mu = np.array([30.0, 10.0, 25.0, 12.0, 0.1])
    a_mu, b_mu = rec_mu + [0.5, -0.3, 0.0, 0.8, 0.0], rec_mu + [2.0, 1.0, -1.5, 0.0, 0.5]
    rec, a, b = _table(rec_mu, sd=1.0, n=3), _table(a_mu, sd=1.0, n=3), _table(b_mu, sd=1.0, n=3)
    ra, rb = residuals(rec, a, sd1), residuals(rec, b, sd1)
    gap, g_sd = chi2_gap(ra, rb, ITEMS)
    assert gap == pytest.approx(chi2(rb, ITEMS)[0] - chi2(ra, ITEMS)[0])
    se = math.sqrt(2 / 3)
    n = 20000   # means of 3 repeats each: recording, simulation a, simulation b
    r = rec_mu + rng.normal(0, 1 / math.sqrt(3), (n, 5))
    sa, sb = a_mu + rng.normal(0, 1 / math.sqrt(3), (n, 5)), b_mu + rng.normal(0, 1 / math.sqrt(3), (n, 5))
    diff = (((sb - r) / se) ** 2).sum(1) - (((sa - r) / se) ** 2).sum(1)
    assert g_sd == pytest.approx(diff.std(), rel=0.05)
    assert gap == pytest.approx(diff.mean(), abs=0.1 * g_sd)


def _problem(theta_true=0.8):
    """Calibrated simulation, a Jacobian, a candidate signature, and a recording = base + signature x theta."""
    base = _table([30.0, 10.0, 25.0, 12.0, 0.10], sd=0.5)
    model = LinearModel(tuple(ITEMS), np.array([30.0, 10.0, 25.0, 12.0, 0.10]),
                        np.array([[4.0, 2.0], [1.0, 0.5], [-2.0, -1.0], [-3.0, 0.5], [0.0, 0.0]]))
    sig = pd.Series([3.0, 2.0, -4.0, -2.5, 0.08], index=ITEMS)       # not in the span of the Jacobian
    rec = _table(base["mean"] + theta_true * sig, sd=0.5)
    return base, rec, model, sig


def test_the_calibration_interval_carries_the_responses_se_through_the_slopes():
    from ricecal.calibrate.doe import Factor
    from ricecal.diagnose.attribution import calibration_interval

    fr, rr = Factor("X5", "friction_rr", "", 0.4, 0.6), Factor("X6", "rolling_rr", "", 0.0, 0.04)
    model = LinearModel(("aor_deg", "discharge_steady_rate_g_s"), np.array([25.0, 15.0]),
                        np.array([[2.0, 0.0], [0.0, -1.0]]))
    base = pd.DataFrame({"se": [0.5, 0.2]}, index=["aor_deg", "discharge_steady_rate_g_s"])
    ci = calibration_interval(model, base, ["aor_deg", "discharge_steady_rate_g_s"], np.array([0.2, -0.5]), (fr, rr))
    # coded SE 0.5 / 2 and 0.2 / 1; natural half-widths 1.96 x 0.25 x 0.1 and 1.96 x 0.2 x 0.02
    assert ci.loc["friction_rr", "se_coded"] == pytest.approx(0.25)
    assert ci.loc["friction_rr", ["low", "high"]].tolist() == pytest.approx([0.52 - 0.049, 0.52 + 0.049], abs=1e-4)
    assert ci.loc["rolling_rr", ["low", "high"]].tolist() == pytest.approx([0.01 - 0.00784, 0.01 + 0.00784], abs=1e-5)
    # a factor that two responses move together: the covariance, not each slope alone
    both = LinearModel(model.items, model.intercept, np.array([[2.0, 1.0], [2.0, 1.0]]))
    assert np.isnan(calibration_interval(both, base, list(model.items), np.zeros(2), (fr, rr))["low"]).all()
    # a rolling friction whose interval reaches below zero is clipped there
    wide = pd.DataFrame({"se": [0.5, 2.0]}, index=base.index)
    assert calibration_interval(model, wide, list(model.items), np.array([0.0, -0.5]), (fr, rr)).loc["rolling_rr", "low"] == 0.0


def test_refit_recovers_the_concealed_parameter_and_the_base_cannot():
    base, rec, model, sig = _problem(0.8)
    sd = pd.Series(0.5, index=ITEMS)
    b = refit("base", base, rec, sd, model, np.zeros(2), ITEMS)
    c = refit("cand", base, rec, sd, model, np.zeros(2), ITEMS, sig, (0.0, 3.0))
    assert c.theta == pytest.approx(0.8, abs=1e-6) and c.chi2 == pytest.approx(0.0, abs=1e-9)
    assert b.chi2 == pytest.approx(22.88, abs=0.01)             # the part the factors cannot reach
    ranking = rank([c], b, 0.01)
    assert ranking.loc[0, "share_explained"] == pytest.approx(1.0)
    assert ranking.loc[0, "delta_bic"] == pytest.approx(-22.88 + math.log(5), abs=0.01)
    name, why = screen(ranking, _spec())
    assert name == "cand" and "explains 100 %" in why


def _frame(means, rec):
    return residuals(rec, _table(means, sd=0.5), pd.Series(0.5, index=ITEMS))


def test_confirm_names_only_what_the_recalibrated_simulation_bears_out():
    base, rec, model, sig = _problem(0.8)
    before = _frame(base["mean"], rec)
    spot_on = _frame(rec["mean"], rec)                                  # the recalibrated run hits the recording
    v = confirm("cand", "why", before, spot_on, ITEMS[:3], ITEMS[3:], 2, _spec())
    assert v.kind == "named" and v.candidate == "cand" and "within noise" in v.text
    half = _frame(base["mean"] + 0.5 * (rec["mean"] - base["mean"]), rec)   # removes 75 % of chi2
    v = confirm("cand", "why", before, half, ITEMS[:3], ITEMS[3:], 2, _spec())
    assert v.kind == "named" and "still exceed the noise" in v.text
    worse_held = _frame(np.r_[rec["mean"].to_numpy()[:3], base["mean"].to_numpy()[3:] - 3.0], rec)
    v = confirm("cand", "why", before, worse_held, ITEMS[:3], ITEMS[3:], 2, _spec())
    assert v.kind == "unexplained" and "held-out" in v.text
    assert confirm("cand", "why", before, None, ITEMS[:3], ITEMS[3:], 2, _spec()).kind == "unexplained"


def test_a_wrong_candidate_is_not_named():
    base, rec, model, sig = _problem(0.8)
    sd = pd.Series(0.5, index=ITEMS)
    wrong = pd.Series([1.0, -1.0, 0.5, 0.0, 0.0], index=ITEMS)     # another direction entirely
    b = refit("base", base, rec, sd, model, np.zeros(2), ITEMS)
    w = refit("wrong", base, rec, sd, model, np.zeros(2), ITEMS, wrong, (0.0, 3.0))
    ranking = rank([w], b, 0.01)
    name, why = screen(ranking, _spec())
    assert name is None and "the best candidate, wrong, fails" in why


def test_candidate_bounds_hold_in_the_refit():
    base, rec, model, sig = _problem(0.8)
    c = refit("cand", base, rec, pd.Series(0.5, index=ITEMS), model, np.zeros(2), ITEMS, sig, (0.0, 0.3))
    assert c.theta == pytest.approx(0.3)


def test_clean_residuals_say_none():
    base, rec, model, sig = _problem(0.0)
    df = residuals(rec, base, pd.Series(0.5, index=ITEMS))
    clean, p, zb = base_is_clean(df, ITEMS, 2, 0.01)
    assert clean and p == pytest.approx(1.0) and zb == pytest.approx(3.09, abs=0.01)   # Bonferroni, 5 items
    shifted = residuals(_table(rec["mean"] + np.array([2.0, 0, 0, 0, 0]), sd=0.5), base, pd.Series(0.5, index=ITEMS))
    assert not base_is_clean(shifted, ITEMS, 2, 0.01)[0]


def test_a_clean_verdict_says_what_it_cannot_rule_out():
    """The "no missing physics" clause: each probed candidate's size below which the rig would miss it,
    or, without probes, that it was not measured."""
    from ricecal.diagnose.detection import DetectionLimit
    from ricecal.diagnose.diagnosis import _cannot_rule_out

    seen = DetectionLimit("plate_friction", 0.45, 0.15, {0.5: 0.31, 0.9: 0.25}, 0.05, 0.8, 9, 1.0)
    hidden = DetectionLimit("wall_friction", 0.45, 0.7, {0.5: None, 0.9: None}, 0.95, 0.0, 9, 0.01)
    text = _cannot_rule_out({"plate_friction": {"detection": seen}, "wall_friction": {"detection": hidden},
                             "cohesion": {"status": "not measured"}})
    assert "plate_friction short of rice-plate" in text and "0.31" in text
    assert "wall_friction anywhere in its range" in text and "0.95" in text
    assert "was not measured" in _cannot_rule_out({})


def test_a_verdict_without_probes_borrows_what_the_rig_can_see_from_its_probed_null(tmp_path):
    """diagnose.detection_from: a diagnosis.json of the same design with every candidate probed; its
    limits stand in where this diagnosis probed nothing, and a file that cannot give them is a note."""
    import dataclasses

    from ricecal.diagnose.detection import DetectionLimit, detection_table, load_detection
    from ricecal.diagnose.diagnosis import _cannot_rule_out, borrowed_detection
    from ricecal.diagnose.spec import parse_diagnose
    from ricecal.errors import ConfigError, InputError

    seen = DetectionLimit("plate_friction", 0.45, 0.15, {0.5: 0.31, 0.9: 0.25}, 0.05, 0.8, 9, 1.0)
    hidden = DetectionLimit("wall_friction", 0.45, 0.7, {0.5: None, 0.9: None}, 0.95, 0.0, 9, 0.01)
    null = tmp_path / "null" / "diagnosis.json"
    null.parent.mkdir()
    null.write_text(json.dumps({"detection": detection_table([seen, hidden]).to_dict("records")}))
    assert [d.row() for d in load_detection(null)] == [seen.row(), hidden.row()]
    design = tmp_path / "design.yaml"
    spec = parse_diagnose({"detection_from": "null/diagnosis.json"}, str(design), 3)
    assert spec.detection_from == tmp_path / "null" / "diagnosis.json"
    notes = []
    limits, shown = borrowed_detection(spec, {}, notes)
    assert [d.candidate for d in limits] == ["plate_friction", "wall_friction"] and shown == "null/diagnosis.json"
    text = _cannot_rule_out({}, limits, shown)
    assert "not probed here" in text and "null/diagnosis.json" in text and "plate_friction short of" in text
    # probes of its own: nothing borrowed
    assert borrowed_detection(spec, {"plate_friction": {"detection": seen}}, notes) == ([], "")
    # a file that cannot give them: a note, and the verdict says the limits were not measured
    for bad in ("{}", "not json", json.dumps({"detection": detection_table([seen]).to_dict("records"),
                                              "detection_from": "null/diagnosis.json"})):
        null.write_text(bad)
        notes = []
        assert borrowed_detection(spec, {}, notes) == ([], "") and "diagnose.detection_from" in notes[0]
        with pytest.raises(InputError, match="detection_from"):
            load_detection(null)
    missing = dataclasses.replace(spec, detection_from=tmp_path / "none" / "diagnosis.json")
    notes = []
    assert borrowed_detection(missing, {}, notes) == ([], "") and "no such diagnosis.json" in notes[0]
    with pytest.raises(ConfigError, match="diagnose.detection_from"):
        parse_diagnose({"detection_from": 3}, str(design), 3)


def test_signature_is_the_difference_of_means():
    a, b = _table([1.0, 2, 3, 4, 5]), _table([2.0, 2, 1, 4, 6])
    assert signature(b, a).tolist() == [1.0, 0.0, -2.0, 0.0, 1.0]


def test_item_table_from_real_piles():
    piles = [profile_from_particles(read_dump(DATA / f"small_pile_hwr_seed{s}.dump")) for s in (1, 2)]
    obs = build_observables(piles)
    t = item_table(obs, ["aor_deg", "pile_height_mm", "discharge_rate_g_s"])
    assert "discharge_rate_g_s" not in t.index                       # no curves given
    assert t.loc["aor_deg", "n"] == 2 and t.loc["aor_deg", "mean"] == pytest.approx(obs.stats["aor_deg"].mean)
    assert (t["kind"] == "profile").sum() == 21 and "profile@0.50" in t.index


# ---------------------------------------------------------------- schema and catalogue
def test_defaults_and_errors():
    s = parse_diagnose(None, "d.yaml", 3)
    assert [f.key for f in s.factors] == ["friction_rr", "rolling_rr"]
    assert s.responses == ("aor_deg", "discharge_rate_g_s") and s.held_out == ("profile",)
    assert [n for n, _ in s.candidates] == list(CATALOGUE)
    bad = [({"factor": {}}, "diagnose.factor"), ({"responses": ["aor"]}, "diagnose.responses"),
           ({"held_out": ["aor_deg"]}, "diagnose.held_out"), ({"candidates": ["magic"]}, "diagnose.candidates"),
           ({"candidates": {"cohesion": {"probe": "x"}}}, "diagnose.candidates.cohesion.probe"),
           ({"factors": {"friction_rr": [0.8, 0.4]}}, "diagnose.factors.friction_rr"),
           ({"responses": ["aor_deg"]}, "diagnose.responses"), ({"via": "ruler"}, "diagnose.via"),
           ({"alpha": 2}, "diagnose.alpha"), ({"attribute_always": "yes"}, "diagnose.attribute_always"),
           ({"probe_seeds": 0}, "diagnose.probe_seeds"), ({"probe_seeds": 2, "tie_seeds": 1}, "diagnose.tie_seeds"),
           ({"tie_seeds": 4}, "diagnose.tie_seeds")]
    assert (s.probe_seeds, s.tie_seeds) == (1, 2)        # probes at one seed; a tie gets a second
    assert parse_diagnose({"probe_seeds": 3}, "d.yaml", 3).tie_seeds == 3
    for raw, key in bad:
        with pytest.raises(ConfigError) as err:
            parse_diagnose(raw, "d.yaml", 3)
        assert err.value.key == key, (raw, err.value)
    with pytest.raises(ConfigError, match="at least 2 seeds"):
        parse_diagnose(None, "d.yaml", 1)


def test_every_candidate_changes_the_design_and_its_base_is_a_no_op(tmp_path):
    from conftest import CAMPAIGNS

    d = load_design(CAMPAIGNS / "test-small.yaml")
    for c in CATALOGUE.values():
        b = c.base(d)
        assert c.apply(d, b) == d, c.name
        changed = c.apply(d, c.probe(d))
        assert changed != d, c.name
        with pytest.raises(ConfigError, match=f"diagnose.candidates.{c.name}"):
            c.apply(d, c.bounds(d)[1] + 1.0)
    assert CATALOGUE["finer_clump"].apply(d, 1.0).sample.spheres_per_grain == 13
    assert CATALOGUE["cohesion"].apply(d, 4000.0).contact.cohesion == "sjkr"
    assert CATALOGUE["plate_friction"].apply(d, 0.2).contact.plate_friction == 0.2


def test_a_recording_made_elsewhere_sets_rig_fill_and_mean_grain(tmp_path):
    """Only the schema: a grains CSV (with its spread), no discharge, another rig and fill mass."""
    import cv2
    import yaml

    from conftest import CAMPAIGNS
    from ricecal.diagnose.base import design_for_recording
    from ricecal.diagnose.observables import observables_from_recording
    from ricecal.measure.recording import load_recording
    from ricecal.measure.synthphoto import synth_pile_photo

    (tmp_path / "photos").mkdir()
    for i, ang in enumerate((28.0, 31.0)):
        img, _ = synth_pile_photo(ang, seed=i, noise_sigma=6)
        cv2.imwrite(str(tmp_path / f"photos/r{i}.png"), img)
    (tmp_path / "grains.csv").write_text((DATA / "grains_hwr.csv").read_text())
    doc = {"sample": "Huanghuazhan white rice", "grains_csv": "grains.csv", "fill_mass_g": 25.0,
           "rig": {"outlet_diameter_mm": 12, "tube_length_mm": 40, "outlet_height_mm": 35},
           "camera": {"mm_per_px": 0.25}, "photos": ["photos/r0.png", "photos/r1.png"]}
    (tmp_path / "recording.yaml").write_text(yaml.safe_dump(doc))
    rec = load_recording(tmp_path)
    assert rec.grain.length_sd_mm > 0                              # the CSV's measured spread
    d = design_for_recording(load_design(CAMPAIGNS / "diagnose" / "design.yaml"), rec)
    assert d.fill_mass_g == 25.0 and d.rig.outlet_diameter_mm == 12 and d.rig.outlet_height_mm == 35
    assert d.sample.grain.length_mm == pytest.approx(rec.grain.length_mm)
    assert d.sample.grain.length_sd_mm is None                     # the base model: the mean grain
    assert d.sample.label == "HWR"                                 # not a token: the design's label
    t = item_table(observables_from_recording(rec), ["aor_deg", "discharge_rate_g_s"])
    assert "discharge_rate_g_s" not in t.index and t.loc["aor_deg", "mean"] == pytest.approx(29.5, abs=1.0)


def test_the_labs_gate_and_kernel_mass_set_the_simulated_gate_and_clump_density(tmp_path):
    import cv2
    import yaml

    from conftest import CAMPAIGNS
    from ricecal.diagnose.base import design_for_recording
    from ricecal.measure.recording import load_recording
    from ricecal.measure.synthphoto import synth_pile_photo
    from ricecal.sim.deck import _context, derive, mixture_for, prepare
    from ricecal.sim.statepoint import statepoints

    (tmp_path / "photos").mkdir()
    cv2.imwrite(str(tmp_path / "photos/r0.png"), synth_pile_photo(30.0, seed=0)[0])
    base = {"grain": {"length_mm": 6.83, "width_mm": 1.98, "thickness_mm": 1.70}, "fill_mass_g": 4.9,
            "rig": {"outlet_diameter_mm": 15, "tube_length_mm": 10, "outlet_height_mm": 20}, "photos": ["photos/r0.png"]}
    design = load_design(CAMPAIGNS / "diagnose" / "design.yaml")

    def made(**extra):
        (tmp_path / "recording.yaml").write_text(yaml.safe_dump({**base, **extra}))
        notes: list[str] = []
        return design_for_recording(design, load_recording(tmp_path), notes), notes
    plain, n0 = made()
    assert plain.simulation.gate_opening_s is None and plain.factors.density_kg_m3 == design.factors.density_kg_m3
    assert "gate: unknown" in n0[0] and "first outflow" in n0[0] and "no kernel mass" in n0[1]
    assert "does not say what its balance weighs" in n0[2] and "outflow" in n0[2]
    _, n_plate = made(balance={"weighs": "plate"})
    assert "balance.weighs: plate" in n_plate[2] and "rolls off" in n_plate[2]
    own, _ = made(gate={"opening_s": plain.rig.default_gate_opening_s()})     # ricecal's own gate: same runs
    assert own.simulation.gate_opening_s is None
    lab, n1 = made(gate={"opening_s": 0.08}, thousand_kernel_weight_g=21.0)
    assert lab.simulation.gate_opening_s == 0.08 and "opened in 0.08 s" in n1[0]
    clump = mixture_for(lab.sample)[0].clump
    assert clump.mass_kg(lab.factors.density_kg_m3) * 1e6 == pytest.approx(21.0, rel=1e-5)   # one clump, one kernel
    sp_plain, sp_lab = statepoints(plain)[0], statepoints(lab)[0]
    assert derive(sp_lab).n_clumps == round(4.9e3 / 21.0)
    assert "gate_opening_s" not in sp_plain.to_dict()["simulation"]           # earlier identities stand
    gate_plain, gate_lab = (_context(sp, derive(sp), "h")["gate"] for sp in (sp_plain, sp_lab))
    deck = prepare(sp_lab, tmp_path / "m").files["in.deck"].decode()
    assert f"move/mesh mesh gate linear {gate_lab['speed_m_s']}" in deck
    assert gate_plain["speed_m_s"] == 1.0
    assert gate_lab["speed_m_s"] == pytest.approx(plain.rig.gate_opening_travel_mm * 1e-3 / 0.08)
    assert gate_lab["steps"] > gate_plain["steps"]


def test_grains_sliding_off_the_plate_are_told_from_a_blow_up(tmp_path):
    from ricecal.sim.results import SUDDEN_LOSS_SHARE, largest_loss_share

    head = "t_s n_funnel_spheres n_spheres ke_per_grain_J\n"
    # measured on the small rig with a 0.05 plate: 9-36 spheres of 1323 at a time
    (tmp_path / "discharge.txt").write_text(head + "0.44 0 1323 1e-6\n0.46 0 1314 1e-6\n0.48 0 1278 1e-7\n"
                                            "0.50 0 1260 1e-8\n")
    assert largest_loss_share(tmp_path, 1323) == pytest.approx(36 / 1323)
    assert largest_loss_share(tmp_path, 1323) < SUDDEN_LOSS_SHARE
    # measured in a 1 mm tap of a jammed 40 g funnel: 22032 -> 441 spheres in one record
    (tmp_path / "discharge.txt").write_text(head + "2.0788768 13860 22032 5e-11\n2.098866 36 441 6e-05\n")
    assert largest_loss_share(tmp_path, 22068) > SUDDEN_LOSS_SHARE
    assert largest_loss_share(tmp_path / "missing", 100) == 1.0


def test_contenders_are_every_significant_candidate_in_the_linear_refits_order():
    from ricecal.diagnose.attribution import contenders

    rk = pd.DataFrame({"candidate": ["a", "b", "c", "d", "e"], "delta_bic": [-21.9, -20.2, -8.0, -17.0, -1.0],
                       "p_lr": [1e-6, 2e-6, 1e-3, 0.02, 0.1],
                       "share_explained": [0.81, 0.75, 0.35, 0.2, 0.05]}).sort_values("delta_bic")
    # d is close to the best BIC but not significant at alpha 0.01; c is significant though 14 behind
    # (a linear refit from a poor base ranks weakly: it is simulated in turn); e passes neither bar.
    # The share is not a bar here: confirm() asks it of the simulation.
    assert contenders(rk, _spec()) == ["a", "b", "c"]
    assert contenders(rk.assign(share_explained=0.1), _spec()) == ["a", "b", "c"]
    assert contenders(rk.assign(p_lr=0.5), _spec()) == []
    name, why = screen(rk.reset_index(drop=True), _spec())
    assert name == "a" and "explains 81 %" in why
    from ricecal.diagnose.attribution import separated
    assert separated({}, {"a": 10.0}, [], 2.0) == (False, None)                  # one alone: nothing to tell apart
    name, why = screen(rk.assign(p_lr=0.05).reset_index(drop=True), _spec())
    assert name is None and "likelihood-ratio p-value is 0.05" in why


def test_a_calibration_on_the_box_edge_widens_the_box_within_the_table3_range_for_rice():
    from ricecal.diagnose.base import widen
    from ricecal.diagnose.spec import parse_diagnose

    f = parse_diagnose({"factors": {"friction_rr": [0.45, 0.75], "rolling_rr": [0.02, 0.08]}}, "d.yaml", 3).factors
    assert widen(f, np.array([0.3, -0.5])) == f                               # inside: unchanged
    hi = widen(f, np.array([1.0, 0.2]))
    assert (hi[0].low, hi[0].high) == (0.45, 0.95) and hi[1] == f[1]          # a box width beyond, clipped at 0.95
    assert widen(f, np.array([-1.0, 0.0])) == f                               # 0.45 is Table 3's low end already
    lo = widen(f, np.array([0.0, -1.0]))
    assert (lo[1].low, lo[1].high) == (0.001, 0.08)                           # clipped at Table 3's 0.001
    assert widen(lo, np.array([0.0, -1.0]))[1] == lo[1]                       # at the Table 3 limit: cannot widen
    wide = parse_diagnose({"factors": {"friction_rr": [0.3, 1.2]}}, "d.yaml", 3).factors
    assert widen(wide, np.array([1.0])) == wide                               # a box beyond Table 3 is not narrowed
    f = parse_diagnose({"factors": {"friction_rr": [0.55, 0.75], "rolling_rr": [0.02, 0.08]}}, "d.yaml", 3).factors
    hi = widen(f, np.array([1.0, 0.2]))
    # the coded points of the old box, re-expressed in the new one, keep their natural values
    x_old = np.array([[-1.0, 1.0], [1.0, -1.0]])
    x_new = np.array([[w.to_coded(o.to_natural(c)) for o, w, c in zip(f, hi, row)] for row in x_old])
    np.testing.assert_allclose([hi[0].to_natural(c) for c in x_new[:, 0]], [0.55, 0.75])


def test_diagnosis_runs_at_a_stable_step_and_retries_a_failed_run_at_half_of_it():
    from dataclasses import replace

    from conftest import CAMPAIGNS
    from ricecal.diagnose.base import stable_step
    from ricecal.sim.statepoint import smaller_step
    from ricecal.sim.statepoint import statepoints

    d = load_design(CAMPAIGNS / "diagnose" / "design.yaml")          # dt_fraction 0.5, restitution 0.4
    notes: list[str] = []
    s = stable_step(d, notes)
    assert s.simulation.dt_fraction == pytest.approx(0.32) and "above the stable limit 0.41" in notes[0]
    ok = replace(d, simulation=replace(d.simulation, dt_fraction=0.25))
    assert stable_step(ok, notes) is ok and len(notes) == 1
    sp = statepoints(s)[0]
    half = smaller_step(sp)
    assert half.simulation.dt_fraction == pytest.approx(0.16) and half.seed == sp.seed
    assert half.factors == sp.factors and half.sample == sp.sample


def test_simulated_candidates_are_separated_only_by_a_gap_beyond_the_noise():
    from ricecal.diagnose.attribution import chi2, residuals, separated

    items = [f"profile@{r:.2f}" for r in (0.2, 0.3, 0.4, 0.5, 0.6, 0.7)]
    rec = pd.DataFrame({"kind": "profile", "r": [0.2, 0.3, 0.4, 0.5, 0.6, 0.7], "mean": 0.0, "sd": 1.0, "n": 3,
                        "floor": 0.0}, index=items)
    sd = pd.Series(1.0, index=items)

    def frame(z):  # simulated means that sit z SE from the recording (SE = sqrt(2/3) at sd 1, n 3 + 3)
        return residuals(rec, rec.assign(mean=np.full(6, z * np.sqrt(2 / 3))), sd)
    good, close, bad = frame(0.5), frame(0.7), frame(3.0)
    fits = {"good": good, "close": close, "bad": bad}
    chi = {n: chi2(f, items)[0] for n, f in fits.items()}
    assert separated({"good": good, "bad": bad}, {k: chi[k] for k in ("good", "bad")}, items, 2.0) == (True, "bad")
    assert separated({"good": good, "close": close}, {k: chi[k] for k in ("good", "close")}, items, 2.0) \
        == (False, "close")


def test_a_factor_that_reaches_the_edge_only_after_another_was_widened_is_widened_too():
    """calibrate() on an exact plane (a stand-in for the piles, not a simulation). The recording
    needs friction_rr 0.9 (beyond the box's 0.75) and rolling_rr 0.09 (beyond 0.08), but with
    friction held at 0.75 the AOR is met at rolling 0.06, inside: the first widening takes only
    friction; solved again, rolling reaches its edge and is widened in turn. Each factor once."""
    from ricecal.diagnose.base import Point, calibrate

    from conftest import CAMPAIGNS

    design = load_design(CAMPAIGNS / "diagnose" / "design.yaml")
    spec = parse_diagnose({"factors": {"friction_rr": [0.45, 0.75], "rolling_rr": [0.02, 0.08]}}, "d.yaml", 3)

    def plane(f, r):  # the AOR falls with friction and rises with rolling; the rate follows friction only
        return [10.0 - 20.0 * f + 100.0 * r, 0.0, 0.0, 30.0 - 10.0 * f, 0.0]

    class Plane:
        def points(self, named, keys, min_ok=2):
            return {label: Point(label, d, _table(plane(d.factors.friction_rr, d.factors.rolling_rr), sd=0.2),
                                 len(d.seeds), ("ok",) * len(d.seeds), ()) for label, d in named}

    notes: list[str] = []
    cb = calibrate(Plane(), spec, design, design, spec.factors, ("aor_deg", "discharge_rate_g_s"),
                   _table(plane(0.9, 0.09), sd=0.2), ITEMS, [], notes)
    fr, rr = cb.factors
    assert (fr.low, fr.high) == (0.45, 0.95) and (rr.low, rr.high) == (0.02, 0.14)   # 0.95: Table 3's end
    assert sum("not yet widened" in n for n in notes) == 1 and not cb.edge
    assert cb.point.design.factors.friction_rr == pytest.approx(0.9, abs=1e-6)
    assert cb.point.design.factors.rolling_rr == pytest.approx(0.09, abs=1e-6)


def test_the_proof_index_lists_the_synthetic_and_the_independent_cases(tmp_path):
    import json
    import shutil

    from conftest import CAMPAIGNS, ROOT
    from ricecal.diagnose.report import write_index

    docs = tmp_path / "docs"
    shutil.copytree(ROOT / "docs" / "diagnose" / "null", docs / "null")
    shutil.copytree(ROOT / "docs" / "diagnose" / "independent-null", docs / "independent-null")
    (docs / "independent-null" / "truth.json").write_text(json.dumps({"case": "null", "concealed": "nothing here"}))
    text = write_index(docs, CAMPAIGNS / "diagnose", ["null", "plate"]).read_text()
    synth, lab = text.split("## Recordings ricecal did not make")
    assert "| [null](null/diagnosis.md) |" in synth and "| plate |" in synth and "not run" in synth
    row = next(ln for ln in lab.splitlines() if ln.startswith("| [null]"))
    assert "(independent-null/diagnosis.md)" in row and "| nothing here | no missing physics |" in row


def test_the_proof_index_puts_the_mid_rigs_calibration_beside_the_labs_truth_and_says_what_each_rig_sees(tmp_path):
    import json
    import shutil

    from conftest import CAMPAIGNS, ROOT
    from ricecal.diagnose.report import write_index

    docs = tmp_path / "docs"
    shutil.copytree(ROOT / "docs" / "diagnose" / "null", docs / "null")
    dx = json.loads((ROOT / "docs" / "diagnose" / "independent-null" / "diagnosis.json").read_text())
    dx.update(calibrated={"friction_rr": 0.52, "rolling_rr": 0.02},
              calibrated_95={"friction_rr": [0.47, 0.57], "rolling_rr": [0.021, 0.04]},
              detection=[{"candidate": "plate_friction", "base": 0.45, "bound": 0.05, "limit_50": 0.31, "limit_90": 0.25},
                         {"candidate": "cohesion", "base": 0.0, "bound": 80000.0, "limit_50": None, "limit_90": None}])
    (docs / "mid-null").mkdir()
    (docs / "mid-null" / "diagnosis.json").write_text(json.dumps(dx))
    (docs / "mid-null" / "truth.json").write_text(json.dumps({"concealed": "nothing", "physics": {"mu_rr": 0.5, "mur_rr": 0.015}}))
    text = write_index(docs, CAMPAIGNS / "diagnose", ["null"]).read_text()
    mid = text.split("## The 16 g mid rig")[1].split("## What each rig can see")[0]
    row = next(ln for ln in mid.splitlines() if ln.startswith("| [null]"))
    assert "(mid-null/diagnosis.md)" in row and "| nothing | no missing physics |" in row
    assert "friction_rr 0.52 (0.47-0.57) (truth inside)" in row and "rolling_rr 0.02 (0.021-0.04) (truth outside)" in row
    assert "| friction_rr 0.5, rolling_rr 0.015 |" in row
    sees = text.split("## What each rig can see")[1]
    assert "| mid rig: half / nine in ten |" in sees and "Not measured on: bench" in sees   # the bench null probed nothing
    plate = next(ln for ln in sees.splitlines() if ln.startswith("| plate_friction"))
    assert "0.31" in plate and "0.25" in plate
    assert "beyond its range" in next(ln for ln in sees.splitlines() if ln.startswith("| cohesion"))


def test_a_candidate_no_setting_of_which_fits_is_simulated_once_at_its_bound():
    """A probe a tenth of the way up cohesion's range cannot see the arch that hangs a funnel up
    near the water-bridge limit: a candidate none of whose settings fits within noise is simulated at its bound."""
    from types import SimpleNamespace

    from conftest import CAMPAIGNS
    from ricecal.diagnose.candidates import water_bridge_cohesion
    from ricecal.diagnose.diagnosis import _at_bound, bound_rung

    d = load_design(CAMPAIGNS / "diagnose" / "design.yaml")
    cb = SimpleNamespace(fit_items=ITEMS, factors=(None, None), spec=parse_diagnose({}, "d.yaml", 3))
    rec = _table([30.0, 20.0, 40.0, 15.0, 0.1])
    poor = residuals(rec, _table([26.0, 24.0, 48.0, 19.0, 0.3]), pd.Series(1.0, index=rec.index))
    clean = residuals(rec, rec, pd.Series(1.0, index=rec.index))
    coh, plate, finer = CATALOGUE["cohesion"], CATALOGUE["plate_friction"], CATALOGUE["finer_clump"]
    top = coh.bounds(d)[1]
    assert top == water_bridge_cohesion(d) == 99_600.0
    steps = [{"value": v} for v in (5000.0, 10400.0, 8660.0)]
    assert bound_rung(coh, d, steps, poor, cb) == top                       # the side the probe points to
    assert bound_rung(coh, d, steps, clean, cb) is None                     # a setting fits: no rung
    assert bound_rung(coh, d, steps + [{"value": top}], poor, cb) is None   # already there
    assert bound_rung(plate, d, [{"value": 0.15}], poor, cb) == pytest.approx(0.05)  # below the base
    assert bound_rung(finer, d, [{"value": 1.0}], poor, cb) is None         # discrete: nothing beyond
    assert "at the catalogue's bound (cohesion energy density 9.96e+04 J/m^3)" in _at_bound(coh, d, top)
    assert _at_bound(coh, d, 20_000.0) == ""


def test_cohesion_tops_out_where_sjkr_pulls_as_hard_as_a_water_bridge():
    """k = 2 gamma / delta, delta the Hertz overlap of the clump's largest spheres under one grain's
    weight: k scales as E*^(2/3) and weight^(-2/3); for the bench HWR ~100 kJ/m^3."""
    from dataclasses import replace as rep

    from conftest import CAMPAIGNS
    from ricecal.diagnose.candidates import WATER_SURFACE_TENSION_N_M, water_bridge_cohesion
    from ricecal.model.factors import youngs_modulus
    from ricecal.model.grain import grain_mixture

    d = load_design(CAMPAIGNS / "diagnose" / "design.yaml")
    f, clump = d.factors, grain_mixture(d.sample.grain, d.sample.spheres_per_grain)[0].clump
    r = max(clump.radii_mm) * 1e-3
    e_star = youngs_modulus(f.shear_modulus_mpa * 1e6, f.poisson_ratio) / (2 * (1 - f.poisson_ratio ** 2))
    delta = (3 * clump.mass_kg(f.density_kg_m3) * 9.81 / (4 * e_star * (r / 2) ** 0.5)) ** (2 / 3)
    assert water_bridge_cohesion(d) == pytest.approx(2 * WATER_SURFACE_TENSION_N_M / delta, rel=2e-3)
    assert 8e4 < water_bridge_cohesion(d) < 1.2e5
    stiff = rep(d, factors=rep(f, shear_modulus_mpa=8 * f.shear_modulus_mpa))
    light = rep(d, factors=rep(f, density_kg_m3=f.density_kg_m3 / 8))
    assert water_bridge_cohesion(stiff) / water_bridge_cohesion(d) == pytest.approx(4.0, rel=3e-3)
    assert water_bridge_cohesion(light) / water_bridge_cohesion(d) == pytest.approx(4.0, rel=3e-3)   # 1/8 the weight


def test_a_run_that_jammed_is_read_up_to_its_first_tap(tmp_path):
    from ricecal.measure.discharge import DischargeCurve, until
    from ricecal.sim.results import first_tap_time_s

    (tmp_path / "liggghts.out").write_text("RICECAL gate_open t=0.300069 n_funnel=2610\n"
                                           "RICECAL tap 1 t=0.605143 n_funnel=1701\n"
                                           "RICECAL tap 2 t=1.095248 n_funnel=846\n")
    assert first_tap_time_s(tmp_path) == pytest.approx(0.605143)
    assert first_tap_time_s(tmp_path / "nowhere") is None
    c = DischargeCurve(np.arange(0.0, 1.0, 0.1), np.minimum(np.arange(0.0, 1.0, 0.1) * 10.0, 3.0))
    cut = until(c, 0.305)
    assert cut.t_s[-1] == pytest.approx(0.3) and cut.mass_g[-1] == pytest.approx(3.0)


def test_a_bound_that_overshoots_is_bracketed_on_the_worst_observable():
    from ricecal.diagnose.diagnosis import bracket_value

    rec = _table([30.0, 20.0, 40.0, 15.0, 4.9])
    sd = pd.Series(1.0, index=rec.index)
    short = residuals(rec, _table([30.5, 20.0, 40.0, 15.0, 0.9]), sd)    # worst item: z -4 at 10 kJ/m^3
    over = residuals(rec, _table([31.0, 20.0, 40.0, 15.0, 6.9]), sd)     # z +2 at 100 kJ/m^3
    item, v = bracket_value(10_000.0, short, 100_000.0, over, ITEMS)
    assert item == ITEMS[4] and v == pytest.approx(70_000.0)             # 10k + 90k * 4 / 6
    assert bracket_value(10_000.0, short, 100_000.0, short, ITEMS) is None   # same sign: no bracket


def test_settings_the_fitted_observables_cannot_tell_from_the_best_are_its_equals():
    from ricecal.diagnose.diagnosis import equally_good

    rec = _table([30.0, 20.0, 40.0, 15.0, 4.9])
    sd = pd.Series(1.0, index=rec.index)
    best = (0.0, residuals(rec, _table([30.5, 20.0, 40.0, 15.0, 4.9]), sd), {"value": 1.0}, None)
    near = (0.0, residuals(rec, _table([31.0, 20.0, 40.0, 15.0, 4.9]), sd), {"value": 2.0}, None)   # z 1 vs 0.5
    far = (0.0, residuals(rec, _table([36.0, 20.0, 40.0, 15.0, 4.9]), sd), {"value": 3.0}, None)    # z 6
    got = equally_good([best, near, far], best, ITEMS, 6.0)
    assert [t[2]["value"] for t in got] == [2.0]             # a gap of 0.75 is noise; 35.75 is not


def test_a_candidate_is_judged_where_its_equals_best_meet_the_held_out_observables():
    from ricecal.diagnose.diagnosis import representative

    rec = _table([30.0, 20.0, 40.0, 15.0, 4.9])
    sd = pd.Series(1.0, index=rec.index)
    fit, held = ITEMS[:3], ITEMS[3:]
    best = (0.25, residuals(rec, _table([30.5, 20.0, 40.0, 21.0, 4.9]), sd), {"value": 1.0}, None)  # held z 6
    near = (1.0, residuals(rec, _table([31.0, 20.0, 40.0, 15.5, 4.9]), sd), {"value": 2.0}, None)  # held z 0.5
    far = (36.0, residuals(rec, _table([36.0, 20.0, 40.0, 15.0, 4.9]), sd), {"value": 3.0}, None)  # fitted z 6
    assert representative([best, near, far], best, fit, held, 6.0) is near
    assert representative([best, near, far], best, fit, [], 6.0) is best     # nothing held out: the best fit
    assert representative([best, far], best, fit, held, 6.0) is best         # far is told apart: not an equal


def test_a_probe_change_is_weighed_against_the_simulations_own_scatter():
    from ricecal.diagnose.attribution import signature_chi2

    point = _table([30.0, 20.0, 40.0, 15.0, 0.1], sd=1.0, n=3)
    assert signature_chi2(point, point, pd.Series(1.0, index=ITEMS), ITEMS) == (0.0, 5, 1.0)
    se = math.sqrt(1 / 3 + 1 / 2)                      # one repeat's sd 1, 3 and 2 seeds
    probe = _table([30.0 + 3 * se, 20.0, 40.0, 15.0, 0.1], sd=1.0, n=2)
    c2, m, p = signature_chi2(probe, point, pd.Series(1.0, index=ITEMS), ITEMS)
    assert (c2, m) == (pytest.approx(9.0), 5) and p == pytest.approx(0.109, abs=1e-3)
    assert signature_chi2(probe, point, pd.Series(1.0, index=ITEMS), ITEMS[1:])[:2] == (0.0, 4)


def _ladder_rig(response, error):
    """What probe_ladder needs of a calibration, with a simulator that answers ``response(design)``
    (an item table, or None: no pile, ``error``) and records the points it was asked for.

    Returns (cb, design, the calibrated point's table, the names asked)."""
    from types import SimpleNamespace

    from conftest import CAMPAIGNS
    from ricecal.diagnose.base import Point

    d = load_design(CAMPAIGNS / "diagnose" / "design.yaml")
    point = _table([30.0, 20.0, 40.0, 15.0, 0.1], sd=1.0, n=3)
    asked = []

    def points(named, keys, min_ok=2):
        asked.extend(n for n, _ in named)
        return {n: Point(n, des, response(des), 2, (), (), error) for n, des in named}

    cb = SimpleNamespace(point=SimpleNamespace(design=d, table=point), spec=parse_diagnose({}, "d.yaml", 3),
                         sd=pd.Series(1.0, index=ITEMS), fit_items=ITEMS, keys=ITEMS, sim=SimpleNamespace(points=points))
    return cb, d, point, asked


def test_a_probe_within_the_scatter_is_simulated_farther_up_its_range():
    """Cohesion's default probe (5 kJ/m^3) leaves a pile within noise; the ladder goes 4x as far
    (20 kJ/m^3), where the change is clear, and stops; a probe with a clear change is kept; a
    discrete candidate has no farther probe; a farther probe with no pile ends the ladder. Every
    probe simulated is returned (attribute() ranks a candidate by the one whose refit fits best)."""
    from ricecal.diagnose.base import Point
    from ricecal.diagnose.diagnosis import probe_ladder

    def response(design):             # AOR rises 1 deg per kJ/m^3 beyond 10 kJ/m^3 (a threshold effect)
        k = design.contact.cohesion_energy_density_rr if design.contact.cohesion else 0.0
        if k > 50_000:
            return None                 # an arch: no pile
        return _table([30.0 + max(0.0, k - 10_000) / 1000, 20.0, 40.0, 15.0, 0.1], sd=1.0, n=2)

    cb, d, point, asked = _ladder_rig(response, "no pile")
    coh, plate, finer = CATALOGUE["cohesion"], CATALOGUE["plate_friction"], CATALOGUE["finer_clump"]
    clear = _table([25.0, 20.0, 40.0, 15.0, 0.1], sd=1.0, n=2)
    notes: list[str] = []
    out = probe_ladder(cb, [coh, plate, finer], {"cohesion": (5000.0, Point("p", d, response(coh.apply(d, 5000.0)), 2, (), ())),
                                                 "plate_friction": (0.15, Point("p", d, clear, 2, (), ())),
                                                 "finer_clump": (1.0, Point("p", d, point, 2, (), ()))}, notes)
    assert asked == ["cohesion-far1"]
    assert [v for v, _ in out["cohesion"]] == [5000.0, 20_000.0]
    assert out["cohesion"][-1][1].table.loc["aor_deg", "mean"] == 40.0
    assert [v for v, _ in out["plate_friction"]] == [0.15] and [v for v, _ in out["finer_clump"]] == [1.0]
    assert "probed 4 times as far from the base value, at cohesion energy density 2e+04 J/m^3" in notes[0]

    asked.clear()
    notes.clear()
    weak = _table([30.2, 20.0, 40.0, 15.0, 0.1], sd=1.0, n=2)      # still within noise at 20 kJ/m^3 ...
    out = probe_ladder(cb, [coh], {"cohesion": (20_000.0, Point("p", d, weak, 2, (), ()))}, notes)
    assert asked == ["cohesion-far1"] and [v for v, _ in out["cohesion"]] == [20_000.0]   # 80 kJ/m^3 arches
    assert "gave no measurable pile (no pile); no farther probe" in notes[-1]


def test_a_probe_far_up_its_range_does_not_climb():
    """A probe within the scatter that lies more than a quarter of the way to its bound (rice-plate
    friction 0.15 from 0.45, the bound 0.05) is not probed again: 4x as far would pass the bound; it
    is said once, while cohesion climbs two rungs (5 -> 20 -> 80 kJ/m^3)."""
    from ricecal.diagnose.base import Point
    from ricecal.diagnose.diagnosis import probe_ladder

    def response(design):             # cohesion sets in beyond 30 kJ/m^3
        k = design.contact.cohesion_energy_density_rr if design.contact.cohesion else 0.0
        return _table([30.0 + max(0.0, k - 30_000) / 1000, 20.0, 40.0, 15.0, 0.1], sd=1.0, n=2)

    cb, d, point, asked = _ladder_rig(response, "")
    coh, plate = CATALOGUE["cohesion"], CATALOGUE["plate_friction"]
    notes: list[str] = []
    out = probe_ladder(cb, [coh, plate], {"cohesion": (5000.0, Point("p", d, point, 2, (), ())),
                                          "plate_friction": (0.15, Point("p", d, point, 2, (), ()))}, notes)
    assert asked == ["cohesion-far1", "cohesion-far2"]
    assert [v for v, _ in out["cohesion"]] == [5000.0, 20_000.0, 80_000.0]
    assert [v for v, _ in out["plate_friction"]] == [0.15]
    said = [n for n in notes if n.startswith("plate_friction")]
    assert len(said) == 1 and "of the way to its bound: no farther probe" in said[0]


# ---------------------------------------------------------------- a setting's own scatter
def _row(mean, sd, n, floor=0.0):
    return pd.Series({"mean": mean, "sd": sd, "n": n, "floor": floor, "kind": "scalar", "r": math.nan})


def test_a_setting_that_scatters_alike_keeps_the_pooled_se():
    a, b = _row(1.45, 0.03, 3), _row(1.40, 0.02, 2)
    assert combined_se(a, b, 0.024) == pytest.approx(0.024 * math.sqrt(1 / 3 + 1 / 2))


def test_a_hung_up_funnel_counts_with_its_own_scatter():
    # the independent wet case at 80 kJ/m^3: the seeds let out 0.81 and 1.60 g (sd 0.56) where the
    # recording's repeats and the free-flowing points pool to 0.024 g
    rec, sim = _row(1.45, 0.05, 3), _row(1.208, 0.562, 2)
    se = combined_se(rec, sim, 0.0236)
    assert se == pytest.approx(math.sqrt(0.0236 ** 2 / 3 + 0.562 ** 2 / 2))
    assert abs((sim["mean"] - rec["mean"]) / se) < 1.0       # was 11 SE under the pooled scatter
    z = residuals(pd.DataFrame([rec.rename("discharged_mass_g")]), pd.DataFrame([sim.rename("discharged_mass_g")]),
                  pd.Series({"discharged_mass_g": 0.0236}))["z"].iloc[0]
    assert abs(z) < 1.0


def test_own_scatter_is_one_sided_and_needs_two_repeats():
    assert own_scatter(_row(0, 0.001, 3), 0.024) == 0.024      # never trusted to scatter less than the pool
    assert own_scatter(_row(0, 5.0, 1), 0.024) == 0.024        # one repeat has no scatter of its own
    assert own_scatter(_row(0, 0.05, 3), 0.0236) == 0.0236     # chi2(2) = 9.0, p 0.011: within chance
    assert own_scatter(_row(0, 0.08, 3), 0.0236) == 0.08       # chi2(2) = 23, p 1e-5: beyond it


# ---------------------------------------------------------------- a second seed for a tie
def test_a_tie_at_one_seed_is_simulated_again_at_two_and_only_the_tied():
    """Modelled settings run at one seed; the tied candidates' settings are simulated again at the
    design's first two seeds (the first seed's run reused from the store), replace their entries in
    ``modelled`` and ``tried``, and a second call has nothing left to add."""
    from dataclasses import replace
    from types import SimpleNamespace

    from conftest import CAMPAIGNS
    from ricecal.diagnose.attribution import residuals
    from ricecal.diagnose.base import Point
    from ricecal.diagnose.diagnosis import more_seeds

    d = load_design(CAMPAIGNS / "diagnose" / "design.yaml")              # seeds 1, 2, 3
    rec = _table([30.0, 20.0, 40.0, 15.0, 0.1], sd=1.0, n=3)
    sd = pd.Series(1.0, index=ITEMS)
    asked = []

    def points(named, keys, min_ok=2):   # at two seeds the plate fits, the wall does not
        asked.extend((n, des.seeds) for n, des in named)
        aor = {"plate_friction-tie": 30.2, "wall_friction-tie": 33.0}
        return {n: Point(n, des, _table([aor[n], 20.0, 40.0, 15.0, 0.1], n=len(des.seeds)), len(des.seeds), (), ())
                for n, des in named}

    cb = SimpleNamespace(point=SimpleNamespace(design=d), spec=parse_diagnose({}, "d.yaml", 3), rec=rec, sd=sd,
                         fit_items=ITEMS, keys=ITEMS, instrument=None, sim=SimpleNamespace(points=points))
    one = replace(d, seeds=d.seeds[:1])

    def entry(aor):
        res = residuals(rec, _table([aor, 20.0, 40.0, 15.0, 0.1], n=1), sd, "after")
        return (chi2(res, ITEMS)[0], res, {"words": f"aor {aor}", "n_ok": 1}, one)

    modelled = {"plate_friction": entry(31.0), "wall_friction": entry(31.1), "cohesion": entry(35.0)}
    tried = {n: [entry(40.0), m] for n, m in modelled.items()}
    notes: list[str] = []
    assert more_seeds(cb, modelled, tried, ["plate_friction", "wall_friction"], notes)
    assert asked == [("plate_friction-tie", (1, 2)), ("wall_friction-tie", (1, 2))]   # not cohesion: not tied
    assert modelled["plate_friction"][3].seeds == (1, 2) and modelled["cohesion"][3].seeds == (1,)
    assert modelled["plate_friction"][0] < modelled["wall_friction"][0]        # two seeds tell them apart
    assert tried["plate_friction"][1] is modelled["plate_friction"] and tried["plate_friction"][0][3].seeds == (1,)
    assert modelled["plate_friction"][2]["n_ok"] == 2
    assert "were not told apart at 1 seed(s) a setting" in notes[-1]
    asked.clear()
    assert not more_seeds(cb, modelled, tried, ["plate_friction", "wall_friction"], notes) and not asked


# ---------------------------------------------------------------- simulated piles seen from several views
def test_a_pile_seen_from_several_views_reads_the_multiview_aor_and_the_cameras_share():
    """A pile seen from 12 camera azimuths (its dump's silhouette) gives the views of the
    multi-view AOR (view 0 the front view); a repeat's value is the mean over its views, its
    view variance the camera's share; the height is the same from every side. One view a repeat
    is the front view as before."""
    from pathlib import Path

    from ricecal.diagnose.simrun import FinishedRun, pile_views
    from ricecal.measure.multiview import multiview_aor

    piles = [read_dump(DATA / f"small_pile_hwr_seed{s}.dump") for s in (1, 2)]
    views = [pile_views(FinishedRun(Path("run"), {}, None, p, None), "dump", n_views=12) for p in piles]
    obs = build_observables(views)
    mv = [multiview_aor(p, 12) for p in piles]
    assert obs.views == 12
    assert obs.samples["aor_deg"] == pytest.approx([m.aor_deg for m in mv], abs=1e-9)
    assert obs.view_var["aor_deg"] == pytest.approx([m.sd_views_deg ** 2 for m in mv], rel=1e-9)
    assert obs.view_var["pile_height_mm"] == pytest.approx([0.0, 0.0], abs=1e-12)
    t = item_table(obs, ["aor_deg", "pile_height_mm"])
    assert t.loc["aor_deg", "views"] == 12
    assert t.loc["aor_deg", "view_var"] == pytest.approx(np.mean([m.sd_views_deg ** 2 for m in mv]))
    assert t.loc["profile@0.50", "views"] == 12 and t.loc["profile@0.50", "view_var"] > 0
    front = build_observables([v[0] for v in views])
    assert front.views == 1 and not front.view_var
    assert front.samples["aor_deg"] == pytest.approx([m.views[0].fit.aor_deg for m in mv], abs=1e-9)
    assert item_table(front, ["aor_deg"]).loc["aor_deg", "views"] == 1


def test_one_photographs_scatter_is_pooled_over_photographs_and_multiview_means():
    """A group of 12-view means scatters by the pile's share only; the camera's share
    (view_var x 11/12) is added back when pooling and taken off again for its own SE."""
    from ricecal.diagnose.attribution import own_scatter, pooled_sd, view_share

    rec = pd.DataFrame({"mean": [30.0], "sd": [2.0], "n": [3], "floor": [0.0], "views": [1], "view_var": [math.nan]},
                       index=["aor_deg"])
    sim = pd.DataFrame({"mean": [31.0], "sd": [1.0], "n": [3], "floor": [0.0], "views": [12], "view_var": [3.0]},
                       index=["aor_deg"])
    assert view_share(sim.loc["aor_deg"]) == pytest.approx(2.75) and view_share(rec.loc["aor_deg"]) == 0.0
    sd = pooled_sd([rec, sim])["aor_deg"]
    assert sd == pytest.approx(math.sqrt((2 * 4.0 + 2 * (1.0 + 2.75)) / 4))
    assert own_scatter(rec.loc["aor_deg"], sd) == pytest.approx(sd)
    assert own_scatter(sim.loc["aor_deg"], sd) == pytest.approx(math.sqrt(sd ** 2 - 2.75))
    old = rec.drop(columns=["views", "view_var"])          # a table without the columns: one view, as before
    assert own_scatter(old.loc["aor_deg"], sd) == pytest.approx(sd)


def test_the_se_of_photographs_against_multiview_means_is_right_on_average():
    """Monte Carlo, as a diagnosis pools: a lab's 3 photographs (pile sd 1, camera sd 2), the
    calibrated point (3 seeds) and 5 calibration points (2 seeds), every simulated pile seen from
    12 views. The mean squared SE of recording minus calibrated point matches the variance of
    that residual (within 8 %; the camera's share, taken off a noisy pooled variance and floored,
    leaves it slightly wide); counting the simulations as photographs would overstate it by half."""
    from ricecal.diagnose.attribution import combined_se, pooled_sd

    rng = np.random.default_rng(7)
    draws = 3000                                  # one item per draw: every table holds all of them

    def table(n, views):
        values = rng.normal(0, 1, (draws, n, 1)) + rng.normal(0, 2, (draws, n, views))
        m = values.mean(axis=2)
        vv = values.var(axis=2, ddof=1).mean(axis=1) if views > 1 else np.full(draws, math.nan)
        return pd.DataFrame({"mean": m.mean(axis=1), "sd": m.std(axis=1, ddof=1), "n": n, "floor": 0.0,
                             "views": views, "view_var": vv}, index=[f"x{i}" for i in range(draws)])

    rec = table(3, 1)
    sims = [table(n, 12) for n in (3, 2, 2, 2, 2, 2)]
    sd = pooled_sd([rec] + sims)
    diff = (rec["mean"] - sims[0]["mean"]).to_numpy()
    se2 = np.array([combined_se(rec.loc[i], sims[0].loc[i], sd[i]) ** 2 for i in rec.index])
    plain = sims[0].drop(columns=["views", "view_var"])
    se2_naive = np.array([combined_se(rec.loc[i], plain.loc[i], sd[i]) ** 2 for i in rec.index])
    truth = (1 + 4) / 3 + (1 + 4 / 12) / 3                    # the residual's variance: 2.11
    assert np.var(diff) == pytest.approx(truth, rel=0.06)
    assert truth <= np.mean(se2) <= 1.08 * truth
    assert np.mean(se2_naive) > 1.4 * truth
