"""The calibration chain (ricecal.calibrate.chain): schema, stage logic, resume, and one real run.

Unit tests use the paper's tables and small synthetic tables. ``TestChainSynthetic`` drives
the chain with a *synthetic response* written into the real run store instead of LIGGGHTS
(clearly no simulation: it tests the chain's bookkeeping, exclusions and resume). The one
test marked ``liggghts`` runs ``ricecal run campaigns/ci.yaml`` through the real CLI and
the real engine at small particle counts.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import yaml

import ricecal.calibrate.chain as C
from conftest import CAMPAIGNS, DATA, needs_liggghts, write_design
from ricecal.calibrate.adaptive import CAUSE_WORDS
from ricecal.calibrate.analysis import analyze_pb, fit_ccd, monotone_crossing, steepest_ascent_bracket
from ricecal.calibrate.spec import TEMPLATE_DIR, TEMPLATE_NAME, parse_campaign
from ricecal.model.design import load_design
from ricecal.calibrate.doe import PAPER_FACTORS, central_composite, paper_ccd, steepest_path_from_effects
from ricecal.errors import ConfigError
from ricecal.sim.results import RESULT_KEYS
from ricecal.sim.runner import RunRecord
from ricecal.fileio import write_json
from ricecal.sim.store import RESULT_NAME, STATEPOINT_NAME

STAGE_FILES = ["screening", "steepest_ascent", "ccd", "target", "verification"]



def _run_campaign(*args, **kw):
    """run_campaign with the CLI's output: stage lines on stdout, stops and problems on stderr."""
    return C.run_campaign(*args, say=print, warn=lambda line: print(line, file=sys.stderr), **kw)

def _spec(**campaign):
    return parse_campaign({"target_aor_deg": 32.38, **campaign}, "test.yaml")


# ---------------------------------------------------------------- schema
def test_defaults_are_the_papers_chain():
    s = _spec()
    assert s.pb_runs == 20 and s.pb_generator == "cyclic" and len(s.screen) == 9
    assert (s.alpha, s.min_factors, s.steps, s.ccd_alpha, s.ccd_center, s.replicates) == (0.05, 2, 6, 0.5, 5, 3)
    assert [(f.low, f.high) for f in s.screen] == [(f.low, f.high) for f in PAPER_FACTORS]


def test_campaign_yamls_validate():
    for name in ("hwr", "dwr", "quick", "ci", "compare/bench-both", "compare/mid-both"):
        d = load_design(CAMPAIGNS / f"{name}.yaml")
        parse_campaign(d.extra["campaign"], d.source, len(d.seeds))


@pytest.mark.parametrize("campaign,key", [
    ({}, "campaign.target_aor_deg"),
    ({"target_aor_deg": "high"}, "campaign.target_aor_deg"),
    ({"target_aor_deg": 30, "screen": {}}, "campaign.screen"),
    ({"target_aor_deg": 30, "screening": {"runs": 10}}, "campaign.screening.runs"),
    ({"target_aor_deg": 30, "screening": {"runs": 8}}, "campaign.screening.runs"),          # 9 factors
    ({"target_aor_deg": 30, "screening": {"ranges": {"X5": [0.9, 0.4]}}}, "campaign.screening.ranges.X5"),
    ({"target_aor_deg": 30, "screening": {"ranges": {"X6": [-0.1, 0.1]}}}, "campaign.screening.ranges.X6"),
    ({"target_aor_deg": 30, "screening": {"factors": ["X5", "bogus"]}}, "campaign.screening.factors"),
    ({"target_aor_deg": 30, "steepest_ascent": {"steps": 2}}, "campaign.steepest_ascent.steps"),
    ({"target_aor_deg": 30, "steepest_ascent": {"centre": "nearest"}}, "campaign.steepest_ascent.centre"),
    ({"target_aor_deg": 30, "steepest_ascent": {"start": {"X6": 0.0}, "step": {"X6": -0.01}}},
     "campaign.steepest_ascent.step.rolling_rr"),
    ({"target_aor_deg": 30, "ccd": {"alpha": -1}}, "campaign.ccd.alpha"),
    ({"target_aor_deg": 30, "verification": {"replicates": 2, "seeds": [10007, 12]}}, "campaign.verification.seeds"),
    ({"target_aor_deg": 30, "jam_retry": {"max_taps": 0}}, "campaign.jam_retry.max_taps"),
])
def test_bad_campaign_names_the_key(campaign, key):
    with pytest.raises(ConfigError) as err:
        parse_campaign(campaign, "c.yaml")
    assert err.value.key == key and "c.yaml" in str(err.value)


def test_bad_campaign_through_the_cli_is_one_line_exit_2(tmp_path):
    design = write_design(tmp_path, base="ci.yaml", campaign={"target_aor_deg": 32.38, "ccd": {"center": -1}})
    proc = subprocess.run([sys.executable, "-m", "ricecal.cli", "run", str(design)], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "campaign.ccd" in proc.stderr
    assert not (tmp_path / "out").exists()                     # nothing was run or written


def test_youngs_modulus_below_the_engine_limit_is_refused_before_any_run(tmp_path, monkeypatch):
    # Table 3's shear modulus 1 MPa gives E = 2.4-2.6 MPa: LIGGGHTS 3.8 stops at once (E >= 5 MPa)
    if "soft_particles" in (TEMPLATE_DIR / TEMPLATE_NAME).read_text():
        pytest.skip("the deck allows soft particles")
    batch = SyntheticBatch()
    monkeypatch.setattr(C, "run_batch", batch)
    design = load_design(write_design(tmp_path, base="ci.yaml", campaign={"target_aor_deg": 25.0,
                                                                          "screening": {"runs": 12}}))
    with pytest.raises(ConfigError) as err:
        _run_campaign(design, None, 1, progress=False)
    assert err.value.key == "campaign.screening.ranges.X3" and "soft_particles" in str(err.value)
    assert batch.ran == []


# ---------------------------------------------------------------- stage logic
def test_selection_on_the_papers_table4():
    t4 = pd.read_csv(DATA / "paper_table4.csv")
    for variety in ("HWR", "DWR"):
        sel, rule, notes = C.select_factors(analyze_pb(t4, variety).table, _spec())
        assert sel == ["friction_rr", "rolling_rr"] and rule == "p < 0.05" and notes == []
    sel, rule, _ = C.select_factors(analyze_pb(t4, "HWR").table, _spec(screening={"top_k": 3}))
    assert sel == ["shear_modulus_mpa", "friction_rr", "rolling_rr"] and "3 largest" in rule   # |1.296| third


def test_selection_fills_up_and_caps_and_says_so():
    table = pd.DataFrame({"factor": ["X1", "X5", "X6", "X8"], "effect": [0.1, -3.0, 9.0, 2.0],
                          "p": [0.9, 0.2, 0.001, 0.5]})
    sel, _, notes = C.select_factors(table, _spec())
    assert sel == ["friction_rr", "rolling_rr"] and "added friction_rr" in notes[0] and "NOT significant" in notes[0]
    table["p"] = [0.01, 0.02, 0.001, 0.03]
    sel, _, notes = C.select_factors(table, _spec(screening={"max_factors": 2}))
    assert sel == ["friction_rr", "rolling_rr"] and "kept the 2 largest" in notes[0]
    sel, rule, notes = C.select_factors(table, _spec(screening={"significant": ["X8", "X9"]}))
    assert sel == ["friction_rs", "rolling_rs"] and "fixed" in rule and "would select" in notes[0]


def test_explicit_path_is_table6_and_partial_paths_are_derived():
    spec = _spec(steepest_ascent={"steps": 6, "start": {"friction_rr": 0.45, "rolling_rr": 0.0},
                                  "step": {"friction_rr": 0.05, "rolling_rr": 0.015}})
    lv = {f.key: (f.low, f.high) for f in PAPER_FACTORS}
    eff = {"friction_rr": 4.946, "rolling_rr": 14.516, "friction_rs": 0.154}
    start, step, notes = C.ascent_plan(spec, ["friction_rr", "rolling_rr"], eff, lv)
    assert start == {"friction_rr": 0.45, "rolling_rr": 0.0} and step == {"friction_rr": 0.05, "rolling_rr": 0.015}
    # a selected factor the path does not name gets the steepest-ascent step relative to the named one
    start, step, notes = C.ascent_plan(spec, ["friction_rr", "rolling_rr", "friction_rs"], eff, lv)
    assert step["friction_rs"] == pytest.approx(0.015 * 0.154 / 14.516 * 0.1 / 0.0745, rel=1e-5)
    assert start["friction_rs"] == 0.35 and any("derived" in n for n in notes)
    _, _, notes = C.ascent_plan(spec, ["rolling_rr", "friction_rs"], eff, lv)
    assert any("friction_rr is named in the path but not selected" in n for n in notes)


def test_derived_path_matches_doe_and_spans_the_base_range():
    spec = _spec(steepest_ascent={"steps": 6})
    lv = {f.key: (f.low, f.high) for f in PAPER_FACTORS}
    eff = {"friction_rr": 4.946, "rolling_rr": 14.516}
    start, step, notes = C.ascent_plan(spec, ["friction_rr", "rolling_rr"], eff, lv)
    assert start == {"friction_rr": 0.45, "rolling_rr": 0.001}
    assert start["rolling_rr"] + 5 * step["rolling_rr"] == pytest.approx(0.15)      # the base factor's range
    ref = steepest_path_from_effects(eff, 6, base_step=0.149 / 5).attrs["step"]
    assert step == pytest.approx(ref, rel=1e-5) and "base factor rolling_rr" in notes[0]
    # a negative effect walks down from the high end
    start, step, _ = C.ascent_plan(spec, ["friction_rr", "rolling_rr"], {"friction_rr": -4.9, "rolling_rr": 14.5}, lv)
    assert step["friction_rr"] < 0 and start["friction_rr"] == 0.95


@pytest.mark.parametrize("variety,levels", [("HWR", {"friction_rr": (0.45, 0.55), "rolling_rr": (0.0, 0.03)}),
                                            ("DWR", {"friction_rr": (0.5, 0.6), "rolling_rr": (0.015, 0.045)})])
def test_bracket_gives_table7_and_the_ccd_is_table8(variety, levels):
    t6 = pd.read_csv(DATA / "paper_table6.csv")
    br = steepest_ascent_bracket(t6, {"HWR": 32.38, "DWR": 33.46}[variety], variety,
                                 factors=["friction_rr", "rolling_rr"])
    got = C.ccd_levels(br.levels)
    assert got == pytest.approx(levels)
    ccd = central_composite(got, 0.5, "circumscribed", 5)
    pd.testing.assert_frame_equal(ccd, paper_ccd(variety), check_exact=False)


def test_bracket_of_one_value_stops():
    with pytest.raises(C.CampaignStop, match="one value"):
        C.ccd_levels(pd.DataFrame([{"factor": "rolling_rr", "low": 0.03, "high": 0.03}]))


def test_replicated_points_get_their_own_seeds():
    ccd = paper_ccd("HWR")
    seeds = C.row_seeds(ccd, ["X5", "X6"], (1, 2))
    assert seeds[:8] == [(1, 2)] * 8
    assert seeds[8:] == [(1, 2), (1001, 1002), (2001, 2002), (3001, 3002), (4001, 4002)]


def test_each_verification_round_takes_its_own_block_of_seeds():
    """Round k's replicates, then the seeds it may add, in the k-th block of max_replicates seeds (or of
    replicates where none may be added): literal primes > 10000."""
    import dataclasses

    from ricecal.calibrate.plan import added_verification_seeds, verification_seeds

    primes = [10007, 10009, 10037, 10039, 10061, 10067, 10069, 10079, 10091, 10093, 10099, 10103, 10111]
    plain = parse_campaign({"target_aor_deg": 32.38, "verification": {"replicates": 3, "refine": 2}}, "c.yaml")
    assert [verification_seeds(plain, k) for k in (1, 2, 3)] == [primes[0:3], primes[3:6], primes[6:9]]
    assert added_verification_seeds(plain, 1) == added_verification_seeds(plain, 2) == []
    grown = dataclasses.replace(plain, max_replicates=6, refine=1)
    assert verification_seeds(grown, 1) == primes[0:3] and added_verification_seeds(grown, 1) == primes[3:6]
    assert verification_seeds(grown, 2) == primes[6:9] and added_verification_seeds(grown, 2) == primes[9:12]
    given = dataclasses.replace(grown, ver_seeds=tuple(primes[12::-1][:12]))   # the same primes, given in reverse
    assert verification_seeds(given, 2) == primes[6:3:-1] and added_verification_seeds(given, 2) == primes[3:0:-1]


def test_aggregate_means_over_ok_seeds_and_keeps_status():
    pts = pd.DataFrame({"run": [1, 2, 3], "X5": [-1, 1, 0]})
    runs = pd.DataFrame({"point": [1, 1, 2, 2, 3, 3], "seed": [1, 2] * 3,
                         "status": ["ok", "ok", "ok", "jammed", "jammed", "failed"],
                         "aor_deg": [30.0, 32.0, 35.0, None, None, None]})
    out = C.aggregate(pts, runs)
    assert out["aor_deg"].tolist()[:2] == [31.0, 35.0] and np.isnan(out["aor_deg"].iloc[2])
    assert out["status"].tolist() == ["ok", "partial", "failed"] and out["n_ok"].tolist() == [2, 1, 0]


def test_pb_exclusion_bounds_the_effects():
    t4 = pd.read_csv(DATA / "paper_table4.csv").rename(columns={"HWR": "aor_deg"})
    syms = [f.symbol for f in PAPER_FACTORS]
    sens = C.pb_exclusion_effects(t4, [3], syms).set_index("factor")
    full = analyze_pb(t4, "aor_deg").table.set_index("factor")["effect"]
    ok = t4[t4.run != 3]
    assert sens.loc["X6", "effect_without"] == pytest.approx(
        ok.aor_deg[ok.X6 > 0].mean() - ok.aor_deg[ok.X6 < 0].mean())
    lo, hi = sens[["effect_if_lowest", "effect_if_highest"]].min(axis=1), sens[["effect_if_lowest",
                                                                                 "effect_if_highest"]].max(axis=1)
    assert ((full >= lo - 1e-9) & (full <= hi + 1e-9)).all()        # the true effects lie inside the bounds
    assert C.pb_exclusion_effects(t4, [], syms) is None


def test_choose_point_on_the_paper_surface_and_when_the_target_is_out_of_reach():
    t8 = pd.read_csv(DATA / "paper_table8.csv")
    fit = fit_ccd(t8, "HWR", levels={"friction_rr": (0.45, 0.55), "rolling_rr": (0.0, 0.03)})
    ch = C.choose_point(fit, _spec(choose={"closest_to": {"friction_rr": 0.5}}))
    assert ch["reached"] and ch["predicted"] == pytest.approx(32.38, abs=1e-6) and len(ch["curve"]) > 10
    assert 0.45 <= ch["natural"]["friction_rr"] <= 0.55 and 0 <= ch["natural"]["rolling_rr"] <= 0.03
    assert "closest to friction_rr=0.5" in ch["rule"]
    far = C.choose_point(fit, parse_campaign({"target_aor_deg": 20.0}))
    assert not far["reached"] and far["curve"] is None and "does not reach 20" in far["notes"][0]
    assert far["predicted"] == pytest.approx(far["model_range"][0])        # the lowest the model gets
    assert all(-1 <= v <= 1 for v in far["coded"].values())


# ---------------------------------------------------------------- the chain, synthetic response
def _synthetic_aor(f, seed: int) -> float:
    noise = int(hashlib.sha256(str(seed).encode()).hexdigest()[:8], 16) / 2 ** 32 - 0.5
    return 12.0 + 18.0 * f.friction_rr + 80.0 * f.rolling_rr + 0.4 * noise


class SyntheticBatch:
    """Stands in for run_batch: writes a synthetic result.json into the real run store.

    ``jam`` decides which state points jam; ``stop_after`` raises KeyboardInterrupt after that
    many new runs (an interrupted campaign).
    """

    def __init__(self, jam=None, stop_after=None, response=_synthetic_aor, blowup=None, multiview=lambda a, sp: a,
                 extra=None):
        self.jam, self.stop_after, self.response, self.ran = jam, stop_after, response, []
        self.extra = extra    # (factors, seed) -> more result keys (e.g. the discharge rate), or None
        self.multiview = multiview  # (front AOR, state point) -> the multi-view AOR, or None: not measured
        self.blowup, self.labels = blowup, []

    def __call__(self, preps, store, engine, workers, timeout_s=None, window=(0.2, 0.8), retry_failed=False,
                 progress=True, on_done=None, label="ricecal run", views=12, require=()):
        self.labels.append(label)
        out = []
        for p in preps:
            done = store.load_result(p.hash)
            if done is not None:
                out.append(RunRecord(p, store.run_dir(p.hash), done, skipped=True))
                continue
            if self.stop_after is not None and len(self.ran) >= self.stop_after:
                raise KeyboardInterrupt
            self.ran.append(p.hash)
            sp, d = p.statepoint, store.run_dir(p.hash)
            d.mkdir(parents=True, exist_ok=True)
            write_json(d / STATEPOINT_NAME, p.identity)
            res = {k: None for k in RESULT_KEYS} | {"statepoint_hash": p.hash, "taps": 0,
                                                    "liggghts_version": "synthetic (no LIGGGHTS)"}
            if self.jam and self.jam(sp):
                res.update(status="jammed", taps=sp.jam.max_taps, error="synthetic jam")
            elif self.blowup and self.blowup(sp):
                res.update(status="failed", error="synthetic blow-up: grains left the simulation box",
                           wall_time_s=120.0, cpu_time_s=60.0)     # a run that shared its core
            else:
                a = self.response(sp.factors, sp.seed)
                res.update(status="ok", aor_deg=a, aor_left_deg=a, aor_right_deg=a)
                mv = self.multiview(a, sp)
                if mv is not None:
                    res["aor_multiview_deg"] = mv
                if self.extra is not None:
                    res.update(self.extra(sp.factors, sp.seed))
            write_json(d / RESULT_NAME, res)
            out.append(RunRecord(p, d, res))
        return out


def _hashes(runs: pd.DataFrame) -> set[str]:
    """The distinct simulations behind rows of a runs table: each row's run and a retried run's first try."""
    return set(runs["statepoint_hash"]) | set(runs["first_hash"].dropna())


def _design(tmp_path, **campaign):
    camp = {"target_aor_deg": 25.0, "screening": {"runs": 12, "ranges": {"X3": [2.1, 3.75]}}, "steepest_ascent": {"steps": 5},
            "ccd": {"alpha": 0.5, "center": 3}, "verification": {"replicates": 3}} | campaign
    return load_design(write_design(tmp_path, base="ci.yaml", seeds=[1, 2], campaign=camp))


def _biased_campaign(tmp_path, monkeypatch, at_verification: float, refine: int, at_stages: float = 0.0):
    """The synthetic chain with 3 verification replicates and ``refine`` rounds, its response raised by
    ``at_verification`` deg at the verification seeds (primes > 10000) and by ``at_stages`` at every
    stage's; returns the design, the campaign folder and its verification.json."""
    def biased(f, seed):
        return _synthetic_aor(f, seed) + (at_verification if seed > 10000 else at_stages)

    monkeypatch.setattr(C, "run_batch", SyntheticBatch(response=biased))
    design = _design(tmp_path, verification={"replicates": 3, "refine": refine})
    assert _run_campaign(design, None, 1, progress=False) == 0
    out = tmp_path / "out" / "campaign"
    return design, out, json.loads((out / "verification.json").read_text())


class TestChainSynthetic:
    def test_two_targets_pin_both_factors_and_every_target_is_verified(self, tmp_path, monkeypatch):
        """``campaign.targets``: the AOR and a discharge rate that moves with friction_rr alone. The AOR
        alone leaves a curve; with the rate the joint solution is the truth's point, its region is
        bounded along both factors, and the verification judges both targets."""
        def rate(f, seed):
            noise = int(hashlib.sha256(f"r{seed}".encode()).hexdigest()[:8], 16) / 2 ** 32 - 0.5
            return {"discharge_rate_g_s": 30.0 - 10.0 * f.friction_rr + 0.2 * noise}

        truth = {"friction_rr": 0.6, "rolling_rr": 0.02}
        aor = 12.0 + 18.0 * truth["friction_rr"] + 80.0 * truth["rolling_rr"]
        monkeypatch.setattr(C, "run_batch", SyntheticBatch(extra=rate))
        targets = {"aor_deg": {"value": aor, "uncertainty": 0.1},
                   "discharge_rate_g_s": {"value": 30.0 - 10.0 * truth["friction_rr"], "sd": 0.1, "repeats": 3}}
        camp = {"screening": {"runs": 12, "ranges": {"X3": [2.1, 3.75]}}, "steepest_ascent": {"steps": 5},
                "ccd": {"alpha": 0.5, "center": 3}, "verification": {"replicates": 3}, "targets": targets}
        design = load_design(write_design(tmp_path, base="ci.yaml", seeds=[1, 2], campaign=camp))
        assert _run_campaign(design, None, 1, progress=False) == 0
        out = tmp_path / "out" / "campaign"
        tgt = json.loads((out / "target.json").read_text())
        sol = tgt["joint"]
        assert [t["response"] for t in sol["targets"]] == ["aor_multiview_deg", "discharge_rate_g_s"]
        ccd = json.loads((out / "ccd.json").read_text())["levels"]
        assert all(lo <= truth[k] <= hi for k, (lo, hi) in ccd.items())   # the path centres the box near it
        for k, v in truth.items():
            assert sol["natural"][k] == pytest.approx(v, abs=0.02 * (ccd[k][1] - ccd[k][0]) + 1e-3)
            iv = sol["intervals"][k]
            assert iv["low"] <= v <= iv["high"] and iv["width_share"] < 0.5
        ver = json.loads((out / "verification.json").read_text())
        assert [t["response"] for t in ver["targets"]] == ["aor_multiview_deg", "discharge_rate_g_s"]
        assert all(t["n"] == 3 for t in ver["targets"]) and isinstance(ver["targets_met"], bool)
        html = (out / "report.html").read_text()
        assert "Targets and their surfaces at the joint solution" in html and "Every target at the verification" in html
        region = pd.read_csv(out / "target.csv")
        assert {"friction_rr", "rolling_rr", "chi2"} <= set(region.columns) and len(region) > 10
        # ricecal report --truth: the same stored runs, the truth set beside the answer (no stage sees it)
        assert _run_campaign(design, None, 1, progress=False, stored_only=True,
                             truth={**design.factors.to_dict(), **truth}) == 0
        beside = json.loads((out / "target.json").read_text())
        assert beside["natural"] == tgt["natural"] and "truth" not in tgt
        t = beside["truth"]
        assert t["inside_region"] and all(t["factors"][k]["inside_interval"] for k in truth)
        assert "Beside the concealed truth" in (out / "report.html").read_text()

    @pytest.mark.parametrize("bias, added", [(0.0, 0), (0.03, 4)])
    def test_a_verification_straddling_the_criterion_adds_seeds_up_to_max_replicates(self, tmp_path, monkeypatch,
                                                                                      bias, added):
        """campaign.verification.max_replicates: seeds are added two at a time while the interval of the
        mean reaches across an edge of the 3 % criterion; a settled verification adds none."""
        def noisy(f, seed):   # the verification seeds' mean pushed onto the criterion's edge
            noise = int(hashlib.sha256(str(seed).encode()).hexdigest()[:8], 16) / 2 ** 32 - 0.5
            return _synthetic_aor(f, seed) + (bias * 25.0 + 0.8 * noise if seed > 10000 else 0.0)

        batch = SyntheticBatch(response=noisy)
        monkeypatch.setattr(C, "run_batch", batch)
        design = _design(tmp_path, verification={"replicates": 3, "max_replicates": 7, "futility": 0})
        assert _run_campaign(design, None, 1, progress=False) == 0
        ver = json.loads((tmp_path / "out" / "campaign" / "verification.json").read_text())
        assert len(ver["seeds_added"]) == added and len(ver["seeds"]) == 3 + added == len(ver["aor_deg"])
        assert ver["settled"] is (added == 0)
        assert ver["seeds"][:3] == [10007, 10009, 10037] and len(set(ver["seeds"])) == len(ver["seeds"])
        html = (tmp_path / "out" / "campaign" / "report.html").read_text()
        assert f"{added} seed(s) were added to the 3 planned" in html
        n = len(batch.ran)
        assert _run_campaign(design, None, 1, progress=False) == 0 and len(batch.ran) == n   # a rerun adds nothing
        if added:   # the last added seed not in the store yet: the stage shows every run so far, not its last batch
            runs = pd.read_csv(tmp_path / "out" / "campaign" / "verification_runs.csv")
            (tmp_path / "out" / runs["statepoint_hash"].iloc[-1] / "result.json").unlink()
            assert C.run_campaign(design, None, 1, progress=False, stored_only=True, out=tmp_path / "part") == 3
            part = pd.read_csv(tmp_path / "part" / "verification_runs.csv")
            assert part["seed"].tolist() == ver["seeds"] and (part["status"] == "not run yet").sum() == 1

    def test_seeds_unlikely_to_settle_the_interval_are_not_run_and_the_round_is_refined(self, tmp_path,
                                                                                        monkeypatch):
        """campaign.verification.futility (default 0.05): a mean near the criterion's edge adds seeds while
        those left may still settle its interval, then stops short of max_replicates; the round counts
        as unsettled and is refined at once on its own block of seeds."""
        from ricecal.calibrate.doe import verification_design

        def noisy(f, seed):   # round 1's seeds read 2.7 % high (0.3 points inside the edge), scattered by 0.8 deg
            noise = int(hashlib.sha256(str(seed).encode()).hexdigest()[:8], 16) / 2 ** 32 - 0.5
            return _synthetic_aor(f, seed) + ((0.027 * 25.0 + 0.8 * noise) if 10000 < seed < 10069 else 0.0)

        batch = SyntheticBatch(response=noisy)
        monkeypatch.setattr(C, "run_batch", batch)
        design = _design(tmp_path, verification={"replicates": 3, "max_replicates": 7, "refine": 1})
        assert _run_campaign(design, None, 1, progress=False) == 0
        out = tmp_path / "out" / "campaign"
        ver = json.loads((out / "verification.json").read_text())
        primes = verification_design({}, 14)["seed"].tolist()
        assert ver["seeds"] == primes[:5] and ver["seeds_added"] == primes[3:5] and not ver["settled"]
        assert ver["verdict"]["passed"]
        assert ver["seeds_left"] == 2 and ver["settle_chance"] < ver["futility"] == 0.05
        assert pd.read_csv(out / "verification_runs.csv")["seed"].tolist() == primes[:5]   # the 2 left never ran
        ref = json.loads((out / "refinement.json").read_text())
        assert ref["because"] == "unsettled" and ref["rounds"][1]["seeds"][:3] == primes[7:10]
        html = (out / "report.html").read_text()
        assert "so they were not run" in html and "2 seed(s) were added to the 3 planned" in html

    def test_a_mean_within_3_pct_whose_interval_the_added_seeds_cannot_settle_is_refined(self, tmp_path,
                                                                                          monkeypatch):
        """With max_replicates and refine, a verification whose mean meets 3 % but whose interval still
        reaches across an edge after every seed it may add is refined: its runs join the fit, the
        target is solved again, and the next round (its own block of seeds) may add seeds as well."""
        from ricecal.calibrate.doe import verification_design

        def noisy(f, seed):   # round 1's seeds read 2.5 % high with scatter: the mean meets 3 %, the interval cannot
            noise = int(hashlib.sha256(str(seed).encode()).hexdigest()[:8], 16) / 2 ** 32 - 0.5
            return _synthetic_aor(f, seed) + ((0.025 * 25.0 + 1.5 * noise) if 10000 < seed < 10069 else 0.0)

        monkeypatch.setattr(C, "run_batch", SyntheticBatch(response=noisy))
        design = _design(tmp_path, verification={"replicates": 3, "max_replicates": 5, "refine": 1, "futility": 0})
        assert _run_campaign(design, None, 1, progress=False) == 0
        out = tmp_path / "out" / "campaign"
        ver = json.loads((out / "verification.json").read_text())
        primes = verification_design({}, 10)["seed"].tolist()
        assert ver["seeds"] == primes[:5] and ver["verdict"]["passed"] and not ver["settled"]
        ref = json.loads((out / "refinement.json").read_text())
        assert ref["because"] == "unsettled" and ref["refined_rounds"] == 1
        assert ref["rounds"][1]["seeds"][:3] == primes[5:8] and set(ref["rounds"][1]["seeds"]) <= set(primes[5:10])
        html = (out / "report.html").read_text()
        assert "its 95 % interval still reached across an edge of it" in html

    def test_compare_responses_fits_one_ccd_on_each_response(self, tmp_path, monkeypatch):
        """``ricecal compare-responses``: the campaign rebuilt from its records on each response, the
        others pinned to its screening and path, so the CCDs are one CCD measured two ways."""
        from ricecal.calibrate.responses import ccd_on_responses
        from ricecal.sim.store import RunStore, archive_runs

        monkeypatch.setattr(C, "run_batch", SyntheticBatch(multiview=lambda a, sp: a - 0.4 - 0.5 * sp.factors.rolling_rr))
        design = _design(tmp_path)
        assert _run_campaign(design, None, 1, progress=False) == 0
        archive_runs(RunStore(design.output_dir), tmp_path / "records")
        rows = ccd_on_responses(design, tmp_path / "records").set_index("response")
        front, multi = rows.loc["aor_deg"], rows.loc["aor_multiview_deg"]
        assert front["n_runs"] == multi["n_runs"] and bool(multi["every_run_holds_it"])
        assert front["solution"] != pytest.approx(multi["solution"])
        # no synthetic run holds an azimuthal AOR: each counts with its front view, and the row says so
        assert not rows.loc["aor_azimuthal_deg", "every_run_holds_it"]

    def test_a_pinned_centre_step_centres_the_ccd_there(self, tmp_path, monkeypatch):
        monkeypatch.setattr(C, "run_batch", SyntheticBatch())
        for sub in ("free", "pinned"):
            (tmp_path / sub).mkdir()
        free = _design(tmp_path / "free")
        assert _run_campaign(free, None, 1, progress=False) == 0
        chosen = json.loads((tmp_path / "free" / "out" / "campaign" / "steepest_ascent.json").read_text())
        other = 2 if chosen["best_step"] != 2 else 3
        pinned = _design(tmp_path / "pinned", steepest_ascent={"steps": 5, "centre": other})
        assert _run_campaign(pinned, None, 1, progress=False) == 0
        s = json.loads((tmp_path / "pinned" / "out" / "campaign" / "steepest_ascent.json").read_text())
        assert (s["best_step"], s["low_step"], s["high_step"]) == (other, other - 1, other + 1)
        assert s["centre_rule"] == f"pinned at step {other}" and any("pinned by campaign" in n for n in s["notes"])
        html = (tmp_path / "pinned" / "out" / "campaign" / "report.html").read_text()
        assert f"CCD centred on step {other}, pinned by the campaign file" in html

    def test_the_multiview_aor_is_the_default_response_and_older_runs_count_with_their_front_view(
            self, tmp_path, monkeypatch):
        """The chain fits and verifies the multi-view AOR; the front view stands beside it, with the
        paper's criterion on it. A run measured before the multi-view AOR (no such key: here every
        screening run) counts with its front view, and its row says so."""
        from ricecal.calibrate.plan import FRONT_FALLBACK

        # the screening varies the shear modulus (never at its mean): its runs have no multi-view AOR
        batch = SyntheticBatch(multiview=lambda a, sp: None if sp.factors.shear_modulus_mpa != 2.375 else a - 0.4)
        monkeypatch.setattr(C, "run_batch", batch)
        design = _design(tmp_path)
        assert _run_campaign(design, None, 1, progress=False) == 0
        out = tmp_path / "out" / "campaign"
        pb = pd.read_csv(out / "screening_runs.csv")
        assert set(pb["response_from"]) <= {FRONT_FALLBACK, "aor_multiview_deg"} and FRONT_FALLBACK in set(pb["response_from"])
        back = pb[pb["response_from"] == FRONT_FALLBACK]
        assert (back["aor_deg"] == back["aor_front_deg"]).all()
        for stage in ("ccd", "verification"):
            runs = pd.read_csv(out / f"{stage}_runs.csv")
            assert set(runs["response_from"]) == {"aor_multiview_deg"}
            assert runs["aor_deg"].to_numpy() == pytest.approx(runs["aor_front_deg"].to_numpy() - 0.4)
        ccd = pd.read_csv(out / "ccd.csv")  # the design points: the front view's mean beside the response's
        assert ccd["aor_deg"].to_numpy() == pytest.approx(ccd["aor_front_deg"].to_numpy() - 0.4)
        ver = json.loads((out / "verification.json").read_text())
        assert ver["response"] == "aor_multiview_deg"
        assert ver["interval"]["mean"] == pytest.approx(ver["front"]["mean"] - 0.4)
        assert ver["front_verdict"]["error_pct"] == pytest.approx((ver["front"]["mean"] - 25.0) / 25.0 * 100)

    def test_whole_chain_jam_exclusion_and_rerun_runs_nothing(self, tmp_path, monkeypatch, capsys):
        jam = (lambda sp: sp.factors.friction_rr > 0.9 and sp.factors.rolling_rr > 0.1
               and sp.factors.density_kg_m3 > 1500)
        batch = SyntheticBatch(jam=jam)
        monkeypatch.setattr(C, "run_batch", batch)
        design = _design(tmp_path)
        assert _run_campaign(design, None, 1, progress=False) == 0
        out = tmp_path / "out" / "campaign"
        for stage in STAGE_FILES:
            assert (out / f"{stage}.csv").is_file() and (out / f"{stage}.json").is_file()
        for png in ("pareto", "steepest_ascent", "response_surface", "verification"):
            assert (out / f"{png}.png").stat().st_size > 1000
        scr = json.loads((out / "screening.json").read_text())
        assert scr["selected"] == ["friction_rr", "rolling_rr"] and scr["excluded_runs"] == [6]
        assert any("excluded" in n and "no longer orthogonal" in n for n in scr["notes"])
        runs = pd.read_csv(out / "screening_runs.csv")
        jammed = runs[runs["point"] == 6]
        assert jammed["jam_retry"].all() and (jammed["taps"] == 10).all() and (jammed["status"] == "jammed").all()
        html = (out / "report.html").read_text()
        assert "jammed first, jammed again after the retry with 10 taps: excluded from the screening analysis" in html
        assert "lowest / highest observed AOR" in html and "Table 9" in html
        ver = json.loads((out / "verification.json").read_text())
        assert len(ver["rel_error_pct"]) == 3 and ver["max_rel_error_pct"] < 2.0 and ver["target_reached"]
        assert ver["verdict"]["passed"] and ver["verdict"]["resolved"] and ver["verdict"]["cause"] is None
        assert "The 3 % criterion on the mean: met: the mean" in html
        assert "3 % criterion on the mean: met" in capsys.readouterr().out
        # each batch's progress bar names its stage, and the jam retries theirs
        assert batch.labels[:2] == ["ricecal run: Plackett-Burman screening", "ricecal run: Plackett-Burman screening, jam retries"]
        assert {"ricecal run: steepest ascent", "ricecal run: CCD", "ricecal run: verification"} <= set(batch.labels)
        n_first, tables = len(batch.ran), {s: (out / f"{s}.csv").read_text() for s in STAGE_FILES}
        assert _run_campaign(design, None, 1, progress=False) == 0
        assert len(batch.ran) == n_first                                    # nothing run the second time
        assert {s: (out / f"{s}.csv").read_text() for s in STAGE_FILES} == tables
        assert "0 run now" in capsys.readouterr().out

    def test_interrupted_campaign_continues_where_it_stopped(self, tmp_path, monkeypatch):
        design = _design(tmp_path)
        full = SyntheticBatch()
        monkeypatch.setattr(C, "run_batch", full)
        (tmp_path / "ref").mkdir()
        _run_campaign(load_design(write_design(tmp_path / "ref", base="ci.yaml", seeds=[1, 2],
                                                campaign=dict(design.extra["campaign"]))), None, 1, progress=False)
        first = SyntheticBatch(stop_after=40)           # PB 24 + path 10 runs, then inside the CCD stage
        monkeypatch.setattr(C, "run_batch", first)
        with pytest.raises(KeyboardInterrupt):
            _run_campaign(design, None, 1, progress=False)
        assert (tmp_path / "out" / "campaign" / "steepest_ascent.csv").is_file()
        assert not (tmp_path / "out" / "campaign" / "ccd.csv").exists()
        rest = SyntheticBatch()
        monkeypatch.setattr(C, "run_batch", rest)
        assert _run_campaign(design, None, 1, progress=False) == 0
        assert len(first.ran) == 40 and len(first.ran) + len(rest.ran) == len(full.ran)
        assert not set(first.ran) & set(rest.ran)
        ref = pd.read_csv(tmp_path / "ref" / "out" / "campaign" / "verification.csv")
        got = pd.read_csv(tmp_path / "out" / "campaign" / "verification.csv")
        assert got["aor_deg"].tolist() == pytest.approx(ref["aor_deg"].tolist())

    def test_the_adaptive_search_runs_a_point_again_with_new_seeds(self, tmp_path, monkeypatch):
        def noisy(f, seed):                               # one run scatters by sd ~1.7 deg: 2.3 x the tolerance
            u = int(hashlib.sha256(f"n{seed}".encode()).hexdigest()[:8], 16) / 2 ** 32 - 0.5
            return _synthetic_aor(f, seed) + 6.0 * u

        monkeypatch.setattr(C, "run_batch", SyntheticBatch(response=noisy))
        design = _design(tmp_path, strategy="adaptive", choose={"closest_to": {"friction_rr": 0.6}},
                         adaptive={"budget": 30, "noise_sd": {"aor_deg": 1.7}, "replicate": "auto"})
        _run_campaign(design, None, 1, progress=False)
        out = tmp_path / "out" / "campaign"
        pts = pd.read_csv(out / "adaptive.csv")
        runs = pd.read_csv(out / "adaptive_runs.csv")
        again = pts[pts["kind"] == "replicate"]
        assert len(again), "a best point on a single run should have been run again"
        coded = pts.set_index("run")[["X5", "X6"]]
        for run in again["run"]:
            near = pts["run"][np.linalg.norm(coded.to_numpy() - coded.loc[run].to_numpy(), axis=1) < 0.1]
            seeds = runs.loc[runs["point"].isin(near), "seed"].tolist()
            assert len(seeds) == len(set(seeds)), f"run {run}: a replicate reused a seed {seeds}"
            assert set(runs.loc[runs["point"] == run, "seed"]).isdisjoint(design.seeds)

    def test_both_strategies_without_a_second_response_aim_at_the_same_point(self, tmp_path, monkeypatch, capsys):
        monkeypatch.setattr(C, "run_batch", SyntheticBatch())
        design = _design(tmp_path, target_aor_deg=25.0, strategy="both", choose={"closest_to": {"friction_rr": 0.6}},
                         adaptive={"budget": 24})
        assert _run_campaign(design, None, 1, progress=False) == 0
        out = tmp_path / "out" / "campaign"
        ad = json.loads((out / "adaptive.json").read_text())
        assert ad["second_response"] is None and ad["reference"]["closest_to"] == {"friction_rr": 0.6}
        assert ad["simulations"] <= 24 and ad["verification"]["n_ok"] == 3
        rows_csv = pd.read_csv(out / "runs.csv")
        searched = rows_csv[rows_csv["stage"].str.startswith("adaptive")]
        assert len(ad["history"]) > 1 and ad["simulations"] == len(_hashes(searched))  # every batch counted
        chain_rows = rows_csv[~rows_csv["stage"].str.startswith("adaptive")]
        chain_sims = pd.read_csv(out / "strategies.csv")["simulations"].iloc[0]
        assert chain_sims == len(_hashes(chain_rows)) < len(chain_rows)   # a shared run counts once
        # a store without the search's last batches: the report stops there but keeps the batches before
        last = searched[searched["stage"] == "adaptive"].drop_duplicates("statepoint_hash")["statepoint_hash"].iloc[-1]
        (tmp_path / "out" / last / "result.json").unlink()
        assert C.run_campaign(design, None, 1, progress=False, stored_only=True, out=tmp_path / "part") == 3
        part = pd.read_csv(tmp_path / "part" / "runs.csv")
        kept = part[part["stage"] == "adaptive"]
        assert (kept["status"] == "not run yet").sum() >= 1
        assert (kept["status"] == "ok").sum() == (searched[searched["stage"] == "adaptive"]
                                                  .drop_duplicates("statepoint_hash")["status"] == "ok").sum() - 1
        point = ad["verification"]["point"]
        # the truth: 12 + 18 f + 80 r = 25 at f = 0.6 gives r = 0.02875
        assert point["friction_rr"] == pytest.approx(0.6, abs=0.03)
        assert 12 + 18 * point["friction_rr"] + 80 * point["rolling_rr"] == pytest.approx(25.0, abs=0.75)
        assert ad["verification"]["interval"]["n"] == 3 and ad["verification"]["rel_error_of_mean_pct"] < 3
        chain = json.loads((out / "target.json").read_text())["natural"]
        assert chain["friction_rr"] == pytest.approx(0.6, abs=0.01)
        ver = json.loads((out / "verification.json").read_text())
        assert ver["interval"]["ci_low"] < ver["mean_aor_deg"] < ver["interval"]["ci_high"]
        cmp_ = pd.read_csv(out / "strategies.csv")
        assert list(cmp_["strategy"]) == ["chain (paper)", "adaptive"] and "second_error_pct" not in cmp_
        assert cmp_[["aor_ci95_low_deg", "aor_ci95_high_deg"]].notna().all().all()
        assert list(cmp_["verdict"]) == ["met", "met"]
        assert not (out / "adaptive_verification.csv").exists()   # a finished search reports it in adaptive.json
        html = (out / "report.html").read_text()
        assert html.count("The 3 % criterion on the mean: met: the mean") == 2   # the chain's and the search's
        assert "the chain&#39;s rule names" in html or "the chain's rule names" in html
        assert "closest to friction_rr = 0.6" in html and (out / "adaptive.png").stat().st_size > 1000
        assert html.count("95 % interval of the mean") == 2 and "takes about" in html
        assert "adaptive: " in capsys.readouterr().out
        # the README's "Calibrated parameters" column of a finished campaign, read from its records
        from ricecal.paper.calibrated import section

        md = section({"HWR": out})
        rows = {ln.split(" | ")[0].strip("| "): ln.split(" | ")[1].rstrip(" |") for ln in md.splitlines()[2:]
                if ln.startswith("| ")}
        assert rows["physical AOR (target)"] == "25.00°" and rows["status"] == "chain finished"
        assert rows["friction_rr (X5)"] == f"{chain['friction_rr']:.4g} (EDEM 0.5)"
        iv = ver["interval"]
        assert rows["verification AOR, multi-view"] == (        # the campaign's response, the front view beside it
            f"{ver['mean_aor_deg']:.2f}° [{iv['ci_low']:.2f}, {iv['ci_high']:.2f}] (95 %, 3 seeds)")
        assert rows["verification AOR, front (mean of L and R)"].startswith(f"{ver['front']['mean']:.2f}° [")
        assert rows["error of the mean vs physical"].endswith("(within 3 %)")
        assert rows["adaptive: simulations, error of the mean"].startswith(
            f"chain (paper) {int(cmp_['simulations'][0])} / ")
        signed = (cmp_["mean_aor_deg"][1] - 25.0) / 25.0 * 100
        assert rows["adaptive: simulations, error of the mean"].endswith(
            f"adaptive {int(cmp_['simulations'][1])} / {signed:+.2f} % (met)")
        assert "**HWR**" in md and "- **Use** the include file" in md and "HWR-verify.yaml" in md
        # a run two stages share (a CCD point on a path step) is one run and its core time once
        rows_csv = pd.read_csv(out / "runs.csv")
        ran = rows_csv.drop_duplicates("statepoint_hash")
        assert len(ran) < len(rows_csv), "the synthetic chain should reuse a path step in its CCD"
        assert rows["runs, core-hours"] == f"{len(ran)}, {ran['wall_time_s'].sum() / 3600:.1f}"
        assert sum(json.loads((out / "campaign.json").read_text())["runs"].values()) == len(ran)

    def test_report_from_the_store_regenerates_the_tables_and_stops_where_runs_are_missing(self, tmp_path,
                                                                                            monkeypatch):
        batch = SyntheticBatch()
        monkeypatch.setattr(C, "run_batch", batch)
        design = _design(tmp_path)
        assert _run_campaign(design, None, 1, progress=False) == 0
        out = tmp_path / "out" / "campaign"
        n = len(batch.ran)
        exe = shutil.which("ricecal") or "ricecal"                 # ricecal report runs nothing: no engine needed
        proc = subprocess.run([exe, "report", str(design.source), "--out", str(tmp_path / "rep")], capture_output=True,
                              text=True, timeout=300, stdin=subprocess.DEVNULL, env={**os.environ, "RICECAL_LIGGGHTS":
                                                                                    "/nonexistent/liggghts"})
        assert proc.returncode == 0, proc.stderr[-2000:]
        assert "verification: AOR" in proc.stdout and "0 run now" in proc.stdout
        for f in sorted(out.glob("*.csv")):
            assert (tmp_path / "rep" / f.name).read_text() == f.read_text(), f.name
        runs = pd.read_csv(out / "runs.csv")
        assert runs["statepoint_hash"].nunique() == n          # a CCD point on a path step is one run, two rows
        assert set(runs["stage"]) == {"screening", "steepest_ascent", "ccd", "verification"}
        assert {"friction_rr", "rolling_rr", "density_kg_m3", "statepoint_hash"} <= set(runs)
        # a store with CCD runs missing: the report stops there and lists the runs so far
        ccd, path = pd.read_csv(out / "ccd_runs.csv"), pd.read_csv(out / "steepest_ascent_runs.csv")
        for h in ccd.loc[~ccd["statepoint_hash"].isin(path["statepoint_hash"]), "statepoint_hash"].iloc[:3]:
            (tmp_path / "out" / h / "result.json").unlink()
        assert C.run_campaign(design, None, 1, progress=False, stored_only=True, out=tmp_path / "part") == 3
        part = pd.read_csv(tmp_path / "part" / "ccd_runs.csv")
        assert (part["status"] == "not run yet").sum() == 3 and (part["status"] == "ok").sum() == len(part) - 3
        html = (tmp_path / "part" / "report.html").read_text()
        assert "Unfinished stage: ccd" in html and "3 of" in html and "Table 6" in html
        assert not (tmp_path / "part" / "verification.csv").exists()

    def test_a_short_path_is_continued_until_it_brackets_the_target(self, tmp_path, monkeypatch):
        # the synthetic AOR rises 2.58 deg a step from 20.1: the target 33.5 lies near step 6 of a planned 3
        batch = SyntheticBatch()
        monkeypatch.setattr(C, "run_batch", batch)
        path = {"steps": 3, "start": {"friction_rr": 0.45, "rolling_rr": 0.0},
                "step": {"friction_rr": 0.01, "rolling_rr": 0.03}}
        design = _design(tmp_path, target_aor_deg=33.5, steepest_ascent=path)
        assert _run_campaign(design, None, 1, progress=False) == 0
        out = tmp_path / "out" / "campaign"
        sa = json.loads((out / "steepest_ascent.json").read_text())
        assert (sa["planned_steps"], sa["steps"], sa["extended_steps"]) == (3, 7, 4)
        assert (sa["bracketed"], sa["best_step"], sa["low_step"], sa["high_step"]) == (True, 6, 5, 7)
        notes = " ".join(sa["notes"])
        assert "extended by 4 step(s) beyond the planned 3" in notes
        assert "rolling_rr is outside its screening range 0.001..0.15 at step(s) 1, 7 (0, 0.18)" in notes
        runs = pd.read_csv(out / "steepest_ascent_runs.csv")
        assert sorted(runs["point"].unique()) == list(range(1, 8)) and len(runs) == 14   # 2 seeds a step
        assert len(set(batch.ran)) == len(batch.ran)                # no step was run twice
        assert sa["ccd_levels"]["rolling_rr"] == pytest.approx([0.12, 0.18])
        # extend: 0 is the paper's fixed path: not bracketed, the CCD on its last two steps
        (tmp_path / "fixed").mkdir()
        design0 = _design(tmp_path / "fixed", target_aor_deg=33.5, steepest_ascent={**path, "extend": 0})
        assert _run_campaign(design0, None, 1, progress=False) == 0
        sa0 = json.loads((tmp_path / "fixed" / "out" / "campaign" / "steepest_ascent.json").read_text())
        assert (sa0["steps"], sa0["bracketed"], sa0["best_step"]) == (3, False, 3)
        assert "extend 0 is used up" in " ".join(sa0["notes"])

    def test_the_monotone_centre_is_recorded_and_spans_the_ccd_around_its_crossing(self, tmp_path, monkeypatch):
        monkeypatch.setattr(C, "run_batch", SyntheticBatch())
        design = _design(tmp_path, steepest_ascent={"steps": 5, "centre": "monotone"})
        assert _run_campaign(design, None, 1, progress=False) == 0
        out = tmp_path / "out" / "campaign"
        sa = json.loads((out / "steepest_ascent.json").read_text())
        path = pd.read_csv(out / "steepest_ascent.csv")
        assert sa["centre_rule"] == "monotone"
        crossing = monotone_crossing(path["aor_deg"].to_numpy(), 25.0)
        assert sa["crossing_step"] == pytest.approx(1 + crossing)
        assert sa["best_step"] == round(sa["crossing_step"]) and sa["low_step"] == max(sa["best_step"] - 1, 1)
        assert sa["least_error_step"] == int(path["rel_error_pct"].idxmin()) + 1
        assert f"CCD centred on step {sa['best_step']} (campaign.steepest_ascent.centre monotone)" in " ".join(sa["notes"])
        ccd = json.loads((out / "ccd.json").read_text())
        by_step = path.set_index("step")
        for k, (lo, hi) in ccd["levels"].items():
            assert (lo, hi) == pytest.approx((by_step.at[sa["low_step"], k], by_step.at[sa["high_step"], k]))

    def test_a_blown_up_run_is_run_again_at_half_the_step(self, tmp_path, monkeypatch):
        # PB run 6 of the 12-run design (friction_rr, rolling_rr and density high) blows up at the design's
        # dt_fraction 0.25 and runs at 0.125
        blow = (lambda sp: sp.factors.friction_rr > 0.9 and sp.factors.rolling_rr > 0.1
                and sp.factors.density_kg_m3 > 1500 and sp.simulation.dt_fraction > 0.2)
        batch = SyntheticBatch(blowup=blow)
        monkeypatch.setattr(C, "run_batch", batch)
        design = _design(tmp_path)
        assert _run_campaign(design, None, 1, progress=False) == 0
        out = tmp_path / "out" / "campaign"
        scr = json.loads((out / "screening.json").read_text())
        assert scr["excluded_runs"] == []                            # the retry gave an AOR: nothing excluded
        runs = pd.read_csv(out / "screening_runs.csv")
        again = runs[runs["dt_retry"]]
        assert sorted(again["point"].unique()) == [6] and (again["status"] == "ok").all()
        assert (again["dt_fraction"] == 0.125).all() and (again["first_status"] == "failed").all()
        assert (runs.loc[~runs["dt_retry"], "dt_fraction"] == 0.25).all()
        assert set(again["first_hash"]).isdisjoint(again["statepoint_hash"])   # the retry is its own run
        assert (again["first_wall_time_s"] == 120.0).all()                      # the first attempt's time is kept
        assert (again["first_cpu_time_s"] == 60.0).all()
        from ricecal.calibrate.status import spent
        n, hours = spent(runs)                                                  # ... and charged with it,
        assert n == runs["statepoint_hash"].nunique() + again["first_hash"].nunique()
        assert hours == pytest.approx(60.0 * again["first_hash"].nunique() / 3600)   # its CPU time, not its wall
        html = (out / "report.html").read_text()
        assert "blew up first; ok after the retry at time step 0.125 t_R: used" in html
        # retry_unstable: false keeps the blow-up and excludes the point, as before
        (tmp_path / "off").mkdir()
        off = _design(tmp_path / "off", retry_unstable=False)
        assert _run_campaign(off, None, 1, progress=False) == 0
        assert json.loads((tmp_path / "off" / "out" / "campaign" / "screening.json").read_text())["excluded_runs"] == [6]

    def test_a_missed_verification_is_refined_with_its_runs_in_the_fit(self, tmp_path, monkeypatch, capsys):
        """The response at the verification seeds (primes > 10000) stands 2 deg above the surface the
        stages saw: the paper's verification misses (cause model), each refinement round refits with
        the verification runs, solves again and moves the point so that the error of the mean falls."""
        design, out, ver = _biased_campaign(tmp_path, monkeypatch, 2.0, refine=3)
        assert not ver["verdict"]["passed"] and ver["verdict"]["cause"] == "model"
        assert "round" not in ver and ver["seeds"] == [10007, 10009, 10037]      # the paper's verification, as before
        ref = json.loads((out / "refinement.json").read_text())
        rounds = ref["rounds"]
        assert [r["round"] for r in rounds] == list(range(1, 2 + ref["refined_rounds"])) and ref["refined_rounds"] >= 1
        errors = [abs(r["rel_error_of_mean_pct"]) for r in rounds]
        assert all(b < a for a, b in zip(errors, errors[1:])), errors     # each round closer to the target
        assert rounds[1]["seeds"] == [10039, 10061, 10067]                  # the next primes: new seeds
        assert ref["mean_aor_deg"] == pytest.approx(rounds[-1]["mean_aor_deg"]) and ref["chosen"]["natural"]
        n_ccd = len(pd.read_csv(out / "ccd.csv"))
        assert ref["refit"]["n_rows"] == n_ccd + 3 * ref["refined_rounds"]  # the CCD's points and every earlier round
        # the solved factor's calibration interval is the CCD's (with the verification runs in the fit it would
        # cover the truth too rarely: ricecal bench-refine)
        iv = json.loads((out / "target.json").read_text())["interval"]
        assert iv["n_rows"] == n_ccd and iv["low"] <= iv["value"] <= iv["high"] and iv["holds_value"]
        assert "calibration_interval" not in ver and "calibration_interval" not in ref
        stop = ref["verdict"]["passed"] or ref["refined_rounds"] == 3
        assert stop and (ref["verdict"]["passed"] == (errors[-1] <= 3.0))
        runs = pd.read_csv(out / "refinement_runs.csv")
        assert len(runs) == 3 * ref["refined_rounds"] and set(runs["round"]) == set(range(2, 2 + ref["refined_rounds"]))
        assert "refinement round 2:" in capsys.readouterr().out
        html = (out / "report.html").read_text()
        assert "6. Refinement (beyond the paper)" in html and (out / "refinement.png").is_file()
        assert "The chain with and without its refinement" in html
        strat = pd.read_csv(out / "strategies.csv")
        assert list(strat["strategy"]) == ["chain (paper)", f"chain + refinement ({ref['refined_rounds']} round(s))"]
        # the records give the same refinement again, running nothing, and the export takes the refined point
        assert C.run_campaign(design, None, 1, progress=False, stored_only=True, out=tmp_path / "again") == 0
        again = json.loads((tmp_path / "again" / "refinement.json").read_text())
        assert again["rounds"] == rounds
        from ricecal.calibrate.export import export_material
        ex = export_material(design, tmp_path / "m", from_campaign=True)
        assert ex.doc["factors"]["rolling_rr"] == pytest.approx(ref["point"]["rolling_rr"], rel=1e-9)
        assert ex.doc["provenance"].startswith(f"Refined by ricecal's campaign ({ref['refined_rounds']} round(s)")
        assert "(refined with the verification runs in the fit)" in ex.doc["factor_origin"]["rolling_rr"]
        # the last round's runs gone (not made yet): status names the refinement, export the paper's point
        from ricecal.calibrate.status import status
        from ricecal.paper.calibrated import _status
        last = runs[runs["round"] == runs["round"].max()]
        for h in last["statepoint_hash"]:
            (tmp_path / "out" / h / RESULT_NAME).unlink()
        st = status(design)
        assert st.stage == "refinement" and st.done == 0 and st.runs == 3 and "refinement" in st.text()
        assert C.run_campaign(design, None, 1, progress=False, stored_only=True, out=tmp_path / "part") == 3
        assert _status(tmp_path / "part").startswith("in progress:") and "refinement 0 of 3 runs" in _status(tmp_path / "part")
        ex = export_material(design, tmp_path / "m3", from_campaign=tmp_path / "part")
        assert ex.doc["provenance"].startswith("Calibrated by ricecal's campaign: verification")

    def test_a_verification_at_the_closest_approach_is_refined_too(self, tmp_path, monkeypatch):
        """Every stage's run stands 8 deg above the response at the verification seeds: the CCD's surface
        does not reach the target, the closest approach is verified and misses (cause surface); its runs
        in the fit bring the target inside the box, and the rounds move towards it."""
        _, out, ver = _biased_campaign(tmp_path, monkeypatch, 0.0, refine=2, at_stages=8.0)
        target = json.loads((out / "target.json").read_text())
        assert not target["reached"] and "interval" not in target and ver["verdict"]["cause"] == "surface"
        ref = json.loads((out / "refinement.json").read_text())
        errors = [abs(r["rel_error_of_mean_pct"]) for r in ref["rounds"]]
        assert ref["refined_rounds"] == 2 and all(b < a for a, b in zip(errors, errors[1:])), errors
        assert ref["chosen"]["solved_for"] and ref["refit"]["n_rows"] == len(pd.read_csv(out / "ccd.csv")) + 3 * 2

    def test_refinement_seeds_beside_the_adaptive_search(self, tmp_path, monkeypatch):
        """With refine, a seeds list holds every round's; the adaptive verification takes the first replicates."""
        monkeypatch.setattr(C, "run_batch", SyntheticBatch(response=lambda f, s: _synthetic_aor(f, s) + 2.0 * (s > 10000)))
        seeds = [10007, 10009, 10037, 10039, 10061, 10067]
        design = _design(tmp_path, strategy="both", adaptive={"budget": 18},
                         verification={"replicates": 3, "refine": 1, "seeds": seeds})
        assert _run_campaign(design, None, 1, progress=False) == 0
        out = tmp_path / "out" / "campaign"
        assert json.loads((out / "verification.json").read_text())["seeds"] == seeds[:3]
        assert json.loads((out / "refinement.json").read_text())["seeds"] == seeds[3:]
        runs = pd.read_csv(out / "runs.csv")
        assert sorted(runs.loc[runs["stage"] == "adaptive_verification", "seed"].unique()) == seeds[:3]
        strategies = list(pd.read_csv(out / "strategies.csv")["strategy"])
        assert strategies[0] == "chain (paper)" and strategies[1].startswith("chain + refinement") and \
            strategies[2].startswith("adaptive")

    def test_refine_0_or_a_met_verification_runs_no_refinement(self, tmp_path, monkeypatch):
        monkeypatch.setattr(C, "run_batch", SyntheticBatch(response=lambda f, s: _synthetic_aor(f, s) + 2.0 * (s > 10000)))
        design = _design(tmp_path)                                    # refine 0: the paper's chain
        assert _run_campaign(design, None, 1, progress=False) == 0
        assert not (tmp_path / "out" / "campaign" / "refinement.json").exists()
        (tmp_path / "met").mkdir()
        monkeypatch.setattr(C, "run_batch", SyntheticBatch())
        met = _design(tmp_path / "met", verification={"replicates": 3, "refine": 2})
        assert _run_campaign(met, None, 1, progress=False) == 0
        assert not (tmp_path / "met" / "out" / "campaign" / "refinement.json").exists()

    def test_unreachable_target_is_reported_not_a_crash(self, tmp_path, monkeypatch, capsys):
        monkeypatch.setattr(C, "run_batch", SyntheticBatch())
        design = _design(tmp_path, target_aor_deg=80.0)
        assert _run_campaign(design, None, 1, progress=False) == 0
        out = tmp_path / "out" / "campaign"
        tgt = json.loads((out / "target.json").read_text())
        assert tgt["reached"] is False and "does not reach 80" in tgt["notes"][0]
        assert "NOT bracketed" in " ".join(json.loads((out / "steepest_ascent.json").read_text())["notes"])
        assert "Target not reached" in (out / "report.html").read_text()
        verdict = json.loads((out / "verification.json").read_text())["verdict"]
        assert not verdict["passed"] and verdict["cause"] == "surface" and verdict["over_pct"] > 5
        assert "target NOT reached" in capsys.readouterr().out

    def test_campaign_folder_keeps_two_campaigns_on_one_store_apart(self, tmp_path, monkeypatch):
        from ricecal.calibrate.export import campaign_origins
        from ricecal.calibrate.spec import campaign_dir

        batch = SyntheticBatch()
        monkeypatch.setattr(C, "run_batch", batch)
        first = _design(tmp_path)
        assert _run_campaign(first, None, 1, progress=False) == 0
        report = (tmp_path / "out" / "campaign" / "report.html").read_bytes()
        ran = len(batch.ran)
        second = _design(tmp_path, folder="campaign-b")  # the same campaign, one store, its own folder
        assert campaign_dir(second) == tmp_path / "out" / "campaign-b"
        assert _run_campaign(second, None, 1, progress=False) == 0
        assert len(batch.ran) == ran  # every run was in the store
        assert (tmp_path / "out" / "campaign-b" / "report.html").is_file()
        assert (tmp_path / "out" / "campaign" / "report.html").read_bytes() == report
        assert campaign_origins(second) == campaign_origins(first) != {}

    def test_too_few_usable_runs_stops_with_a_report(self, tmp_path, monkeypatch, capsys):
        monkeypatch.setattr(C, "run_batch", SyntheticBatch(jam=lambda sp: sp.factors.friction_rr > 0.9))
        assert _run_campaign(_design(tmp_path), None, 1, progress=False) == 3
        html = (tmp_path / "out" / "campaign" / "report.html").read_text()
        assert "The campaign stopped" in html and "a main-effects model needs 11" in html
        assert "campaign stopped" in capsys.readouterr().err


# ---------------------------------------------------------------- real LIGGGHTS
@pytest.mark.liggghts
@needs_liggghts
def test_ci_campaign_through_the_cli(tmp_path):
    """The whole chain at small particle counts with the real engine (~5 min on 2 cores)."""
    design = write_design(tmp_path, base="ci.yaml")
    exe = shutil.which("ricecal") or "ricecal"
    cmd = [exe, "run", str(design), "--no-progress", "--workers", os.environ.get("RICECAL_TEST_WORKERS", "2")]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=1800, stdin=subprocess.DEVNULL)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = tmp_path / "out" / "campaign"
    for stage in STAGE_FILES:
        assert (out / f"{stage}.csv").is_file() and (out / f"{stage}.json").is_file(), stage
    assert (out / "report.html").is_file()
    ver = json.loads((out / "verification.json").read_text())
    assert len(ver["rel_error_pct"]) + len(ver["excluded_runs"]) == 2
    assert all(np.isfinite(ver["rel_error_pct"]))
    assert "verification: AOR" in proc.stdout and "relative error" in proc.stdout
    assert "Verification: simulated AOR" in (out / "report.html").read_text()
    runs = pd.concat([pd.read_csv(out / f"{s}_runs.csv") for s in STAGE_FILES if s != "target"])
    assert set(runs["status"]) <= {"ok", "jammed", "failed", "timeout"}
    assert (runs["status"] == "ok").sum() >= 15
    print(f"\nci campaign: verification AOR {ver['aor_deg']} vs {ver['point']} -> errors {ver['rel_error_pct']} %")
    # the adaptive mode ran after the chain (strategy: both) and the report compares the two
    ad = json.loads((out / "adaptive.json").read_text())
    assert ad["simulations"] <= ad["budget"] == 10
    assert ad["history"] and ad["history"][-1]["decision"].startswith("verify")
    arun = pd.read_csv(out / "adaptive_runs.csv")
    assert ad["simulations"] == len(_hashes(arun))
    assert arun.loc[arun["status"] == "ok", "discharge_rate_g_s"].gt(0).all()
    cmp_ = pd.read_csv(out / "strategies.csv")
    assert list(cmp_["strategy"]) == ["chain (paper)", "adaptive"]
    assert cmp_["simulations"].iloc[0] == len(_hashes(runs)) and cmp_["simulations"].iloc[1] == ad["simulations"]
    assert np.isfinite(cmp_[["aor_error_of_mean_pct", "second_error_pct"]].to_numpy(float)).all()
    causes = "|".join(re.escape(w) for w in CAUSE_WORDS.values())
    assert cmp_["verdict"].str.match(rf"^(met|missed by [0-9.]+ points: ({causes}))$").all()
    html = (out / "report.html").read_text()
    assert "Chain against adaptive" in html and "Adaptive verification" in html and (out / "adaptive.png").is_file()
    assert "adaptive:" in proc.stdout

    results = sorted((tmp_path / "out").glob("*/result.json"))
    mtimes = {p: p.stat().st_mtime_ns for p in results}
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=600, stdin=subprocess.DEVNULL)
    assert again.returncode == 0, again.stderr[-2000:]
    # the rerun runs nothing (no wall-clock bound: the machine may be busy; what matters is the work)
    assert "runs to do" not in again.stderr and "0 run now" in again.stdout
    assert {p: p.stat().st_mtime_ns for p in results} == mtimes

    # Two targets from a synthetic recording (3 repeats, photos and balance) made at the chain's verified
    # point: the same store and CCD (its centre pinned to the chain's step), so only the recording's
    # runs and the verification are new; the report solves both targets and judges both.
    truth = yaml.safe_load(design.read_text())
    truth.update(name="ci-truth", output=str(tmp_path / "truth"), seeds=[101, 102, 103], synth={"seed": 11},
                 factors={k: v for k, v in ver["point"].items()})
    truth.pop("campaign")
    (tmp_path / "truth.yaml").write_text(yaml.safe_dump(truth, sort_keys=False))
    syn = subprocess.run([exe, "synth", str(tmp_path / "truth.yaml"), str(tmp_path / "rec"), "--no-progress",
                          "-j", os.environ.get("RICECAL_TEST_WORKERS", "2")], capture_output=True, text=True,
                         timeout=900, stdin=subprocess.DEVNULL)
    assert syn.returncode == 0, syn.stderr[-2000:]
    two = yaml.safe_load(design.read_text())
    step = json.loads((out / "steepest_ascent.json").read_text())["best_step"]
    camp = two["campaign"]
    for k in ("target_aor_deg", "adaptive"):
        camp.pop(k)
    camp.update(strategy="chain", folder="campaign-targets", targets={
        "recording": str(tmp_path / "rec"), "aor_deg": "recording", "discharge_rate_g_s": "recording"})
    camp["steepest_ascent"] = {**camp.get("steepest_ascent", {}), "centre": int(step), "extend": 0}
    (tmp_path / "two.yaml").write_text(yaml.safe_dump(two, sort_keys=False))
    both = subprocess.run([exe, "run", str(tmp_path / "two.yaml"), "--no-progress", "--workers",
                           os.environ.get("RICECAL_TEST_WORKERS", "2")], capture_output=True, text=True,
                          timeout=1800, stdin=subprocess.DEVNULL)
    assert both.returncode == 0, both.stderr[-3000:]
    out2 = tmp_path / "out" / "campaign-targets"
    tgt = json.loads((out2 / "target.json").read_text())
    assert [t["response"] for t in tgt["joint"]["targets"]] == ["aor_multiview_deg", "discharge_rate_g_s"]
    assert all(t["repeats"] == 3 and t["source"] == str(tmp_path / "rec") for t in tgt["joint"]["targets"])
    assert set(tgt["joint"]["intervals"]) == set(json.loads((out / "ccd.json").read_text())["levels"])
    ver2 = json.loads((out2 / "verification.json").read_text())
    assert [t["response"] for t in ver2["targets"]] == ["aor_multiview_deg", "discharge_rate_g_s"]
    assert all(t["n"] >= 1 for t in ver2["targets"]) and "targets_met" in ver2
    assert "discharge rate:" in both.stdout and "Targets and their surfaces" in (out2 / "report.html").read_text()
    rep = subprocess.run([exe, "report", str(tmp_path / "two.yaml"), "--truth", str(tmp_path / "truth.yaml")],
                         capture_output=True, text=True, timeout=600, stdin=subprocess.DEVNULL)
    assert rep.returncode == 0, rep.stderr[-2000:]
    beside = json.loads((out2 / "target.json").read_text())["truth"]
    assert set(beside["factors"]) == set(tgt["joint"]["intervals"]) and "inside_region" in beside
    assert "Beside the concealed truth" in (out2 / "report.html").read_text()
    assert pd.read_csv(out2 / "ccd_runs.csv")["statepoint_hash"].tolist() == \
        pd.read_csv(out / "ccd_runs.csv")["statepoint_hash"].tolist()      # the same CCD runs
    print(f"two targets: {tgt['joint']['natural']} (truth {ver['point']}), verification {ver2['targets']}")


def test_a_report_removes_the_tables_of_stages_it_no_longer_has(tmp_path):
    for name in ("adaptive_verification.csv", "adaptive_verification.json", "adaptive_verification_runs.csv",
                 "ccd.csv", "ccd_anova.csv", "strategies.csv", "beside-paper.md", "notes.csv"):
        (tmp_path / name).write_text("x")
    removed = C.remove_stale_stage_files(tmp_path, {"screening", "steepest_ascent", "adaptive"}, with_comparison=False)
    assert sorted(f.name for f in removed) == ["adaptive_verification.csv", "adaptive_verification.json",
                                               "adaptive_verification_runs.csv", "ccd.csv", "ccd_anova.csv",
                                               "strategies.csv"]
    assert sorted(f.name for f in tmp_path.iterdir()) == ["beside-paper.md", "notes.csv"]   # not a stage's: kept
    assert C.remove_stale_stage_files(tmp_path, set()) == []


def test_a_stopped_stage_loses_its_fit_and_the_report_redraws_its_figures(tmp_path):
    """A CCD started again on a new box (its runs so far, no fit) must not keep the old box's
    ANOVA, nor the old surface's figure; what the stages have, the report draws again."""
    for name in ("ccd.csv", "ccd_anova.csv", "response_surface.png", "verification.png", "pareto.png"):
        (tmp_path / name).write_text("x")
    stages = {"screening": {}, "steepest_ascent": {}, "ccd": {"stage": "ccd", "stopped": True}}
    removed = C.remove_stale_stage_files(tmp_path, stages)
    assert sorted(f.name for f in removed) == ["ccd_anova.csv", "pareto.png", "response_surface.png",
                                               "verification.png"]
    assert [f.name for f in tmp_path.iterdir()] == ["ccd.csv"]     # the stopped stage's runs so far: rewritten
