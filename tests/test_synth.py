"""``ricecal synth``: a recording made from a truth simulation, stating nothing of its physics.

The fast tests write recordings from run directories built around the committed
small-rig dumps; the real one runs a small truth with LIGGGHTS (campaigns/test-small.yaml,
seeds 1 and 2 — in a full session the same runs as the reference campaign, so no extra
simulation) and measures the recording back.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from conftest import CAMPAIGNS, DATA, needs_liggghts
from ricecal.model.design import load_design
from ricecal.errors import ConfigError
from ricecal.measure.photos import measure_particles_as_photo
from ricecal.diagnose.observables import compare, observables_from_recording
from ricecal.measure.recording import load_recording
from ricecal.diagnose.simrun import load_finished_run, observables_from_runs
from ricecal.diagnose.synth import SynthSpec, parse_synth, write_recording

#: A truth whose every physical setting is distinctive, so a leak would be seen.
SECRET_FACTORS = {"friction_rr": 0.6180339, "rolling_rr": 0.2718281, "friction_rs": 0.4142135,
                  "restitution_rr": 0.3183098}
SECRET_CONTACT = {"rolling_friction": "epsd2", "cohesion": "sjkr2", "cohesion_energy_density_rr": 31415.9,
                  "cohesion_energy_density_rs": 27182.8}
SECRET_SEEDS = [4242, 7777]
FORBIDDEN_WORDS = ("cohesion", "cohesive", "sjkr", "friction", "rolling", "restitution", "poisson", "shear",
                   "modulus", "density", "factor", "seed", "statepoint", "hash", "epsd2", "cdt", "truth",
                   "secret", "liggghts", "energy", "moist")
ALLOWED_FILE = re.compile(r"^(recording\.yaml|photos/repeat\d+\.png|discharge/repeat\d+\.csv)$")


def _truth_yaml(tmp_path: Path, runs_dir: Path, secret: bool = True, **synth) -> Path:
    data = yaml.safe_load((CAMPAIGNS / "test-small.yaml").read_text())
    data["output"] = str(runs_dir)
    if secret:
        data["name"] = "truth-cohesive-secret"
        data["factors"] = {**data["factors"], **SECRET_FACTORS}
        data["contact"] = SECRET_CONTACT
        data["seeds"] = SECRET_SEEDS
    if synth:
        data["synth"] = synth
    path = tmp_path / "truth-cohesive-secret.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _fake_run(folder: Path, dump: str, design, seed: int) -> Path:
    """A finished run directory as the runner leaves it, around a committed final.dump."""
    folder.mkdir(parents=True)
    shutil.copyfile(DATA / dump, folder / "final.dump")
    n_grains, nsph, t_gate = 147, 9, 0.2
    t = np.round(np.arange(1, 31) * 0.02, 6)
    left = np.clip(1.0 - (t - t_gate - 0.02) / 0.14, 0.0, 1.0)
    rows = [f"{ti:g} {int(round(n_grains * li)) * nsph} {n_grains * nsph} 1e-9" for ti, li in zip(t, left)]
    (folder / "discharge.txt").write_text("t_s n_funnel_spheres n_spheres ke_per_grain_J\n" + "\n".join(rows) + "\n")
    (folder / "result.json").write_text(json.dumps({
        "status": "ok", "t_gate_s": t_gate, "n_grains": n_grains, "n_spheres_per_grain": nsph,
        "grain_mass_mg": 16.316, "statepoint_hash": folder.name, "seed": seed}))
    sp = {"rig": design.rig.as_dict(), "contact": SECRET_CONTACT, "factors": SECRET_FACTORS, "seed": seed}
    (folder / "statepoint.json").write_text(json.dumps({"statepoint": sp, "inputs": {}}))
    return folder


def assert_nothing_leaks(out: Path, secrets: list[str], numbers_in: tuple[str, ...] = (".yaml", ".csv")) -> None:
    """No forbidden word in any name or file, no secret number among the numbers of ``numbers_in`` files."""
    files = sorted(p for p in out.rglob("*") if p.is_file())
    assert files
    for p in files:
        rel = p.relative_to(out).as_posix()
        assert ALLOWED_FILE.match(rel), f"unexpected file {rel}"
        data = p.read_bytes().lower()
        for word in FORBIDDEN_WORDS + tuple(s.lower() for s in secrets if not s.replace(".", "").isdigit()):
            if p.suffix == ".png" and len(word) < 5:
                continue  # a 4-letter word in compressed pixels would be chance, not a leak
            assert word.encode() not in data, f"{rel} contains {word!r}"
        if p.suffix in numbers_in:
            tokens = set(re.split(r"[\s,:\[\]{}]+", p.read_text()))
            numbers = {float(tok) for tok in tokens if re.fullmatch(r"-?\d+(\.\d*)?(e-?\d+)?", tok)}
            for s in secrets:
                if s.replace(".", "").isdigit():
                    assert float(s) not in numbers, f"{rel} contains the number {s}"


def _secrets(extra: list[str] = ()) -> list[str]:
    vals = [str(v) for v in SECRET_FACTORS.values()] + [str(v) for v in SECRET_CONTACT.values()]
    return vals + [str(s) for s in SECRET_SEEDS] + list(extra)


def test_recording_from_runs_states_nothing_of_the_truth(tmp_path):
    truth = _truth_yaml(tmp_path, tmp_path / "runs", noise_sigma=5.0, seed=99, jpeg_quality=85)
    design = load_design(truth)
    spec = parse_synth(design.extra["synth"], design.source)
    hashes = ["0123abcd4567ef89", "fedc9876ba543210"]
    dirs = [_fake_run(tmp_path / "runs" / h, f"small_pile_hwr_seed{i + 1}.dump", design, s)
            for i, (h, s) in enumerate(zip(hashes, SECRET_SEEDS))]
    runs = [load_finished_run(d) for d in dirs]
    assert runs[0].outflow.mass_g[-1] == pytest.approx(147 * 0.016316)
    out = tmp_path / "recording"
    write_recording(design, spec, runs, out)
    assert_nothing_leaks(out, _secrets(hashes + ["99"]))
    rec = load_recording(out)
    assert len(rec.photos) == len(rec.discharge) == 2
    assert rec.camera.mm_per_px == 0.125 and rec.camera.plate_row_px is not None
    assert rec.fill_mass_g == 2.4 and rec.rig.outlet_height_mm == 12.0
    curve = rec.discharge_curves()[0]
    assert np.allclose(np.diff(curve["t_s"]), 0.02)
    # the balance sees the first grains after the fall from the outlet, 12 mm: sqrt(2 h / g) = 49 ms
    first = curve.loc[curve["mass_g"] > 0.05, "t_s"].iloc[0]
    assert 0.02 + 0.049 <= first <= 0.02 + 0.049 + 0.04
    assert curve["mass_g"].iloc[-1] == pytest.approx(2.398, abs=0.05)
    # measured back: the photo path of ricecal measure on the synthetic photos
    rec_obs = observables_from_recording(rec)
    sim_obs = observables_from_runs(dirs, via="dump")
    df = compare(rec_obs, sim_obs)
    assert abs(df.loc[df["observable"] == "aor_deg", "residual"].item()) < 1.0
    assert abs(df.loc[df["observable"] == "discharge_start_s", "residual"].item()) < 0.02


@pytest.mark.parametrize("synth,key", [
    ({"noise": 3}, "synth.noise"),
    ({"mm_per_px": -0.1}, "synth.mm_per_px"),
    ({"mm_per_px": "fine"}, "synth.mm_per_px"),
    ({"jpeg_quality": 0}, "synth.jpeg_quality"),
    ({"seed": 1.5}, "synth.seed"),
    ({"polarity": "grey"}, "synth.polarity"),
    ({"balance_interval_s": 0}, "synth.balance_interval_s"),
    ({"label": ""}, "synth.label"),
    ({"stated_rig": {"outlet_height": 20}}, "synth.stated_rig.outlet_height"),
    ({"stated_rig": {"outlet_height_mm": -20}}, "synth.stated_rig.outlet_height_mm"),
    ({"stated_rig": [20]}, "synth.stated_rig"),
])
def test_bad_synth_settings_name_the_key(synth, key):
    with pytest.raises(ConfigError) as err:
        parse_synth(synth, "truth.yaml")
    assert err.value.key == key
    with pytest.raises(ConfigError, match="synth: must be a mapping"):
        parse_synth([1, 2])
    assert parse_synth(None) == SynthSpec()


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "ricecal.cli", *args], capture_output=True, text=True, timeout=120,
                          cwd=cwd, env={**os.environ, "RICECAL_LIGGGHTS": "/nonexistent/liggghts"})


@pytest.mark.parametrize("case", ["bad-key", "out-in-runs", "out-not-empty", "two-runs", "workers"])
def test_synth_cli_refuses_bad_input_before_running(tmp_path, case):
    truth = _truth_yaml(tmp_path, tmp_path / "runs", **({"noise": 3} if case == "bad-key" else {}))
    out = tmp_path / "rec"
    args = []
    if case == "out-in-runs":
        out = tmp_path / "runs" / "rec"
    elif case == "out-not-empty":
        out.mkdir()
        (out / "notes.txt").write_text("mine")
    elif case == "two-runs":
        data = yaml.safe_load(truth.read_text())
        data["runs"] = [{"friction_rr": 0.5}, {"friction_rr": 0.6}]
        truth.write_text(yaml.safe_dump(data))
    elif case == "workers":
        args = ["--workers", "0"]
    proc = _cli("synth", str(truth), str(out), *args, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ricecal: ") and "Traceback" not in proc.stderr
    assert {"bad-key": "synth.noise", "out-in-runs": "apart from the truth runs", "out-not-empty": "notes.txt",
            "two-runs": "runs:", "workers": "--workers"}[case] in lines[0]
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").glob("*/result.json"))
    if case == "out-not-empty":
        assert (out / "notes.txt").read_text() == "mine"


@pytest.mark.liggghts
@needs_liggghts
def test_synth_real_truth_measured_back(tmp_path, tmp_path_factory):
    # the reference campaign's runs (tests/smallrig.py): shared within a session, made here otherwise
    runs_dir = tmp_path_factory.getbasetemp() / "small-rig-reference" / "out"
    truth = _truth_yaml(tmp_path, runs_dir, secret=False, balance_interval_s=0.01, seed=3)
    out = tmp_path / "recording"
    ricecal = shutil.which("ricecal") or "ricecal"
    proc = subprocess.run([ricecal, "synth", str(truth), str(out), "--workers", "1", "--no-progress"],
                          capture_output=True, text=True, timeout=900, cwd=tmp_path, stdin=subprocess.DEVNULL)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "recording of 2 repeat(s)" in proc.stdout
    rec = load_recording(out)
    assert len(rec.photos) == len(rec.discharge) == 2
    check_measured_back(out, runs_dir, truth)


def check_measured_back(out: Path, runs_dir: Path, truth: Path) -> None:
    """The real test's checks of a recording written from the truth runs in ``runs_dir``."""
    rec = load_recording(out)
    ricecal = shutil.which("ricecal") or "ricecal"
    table = pd.read_csv(runs_dir / "results.csv").sort_values("seed")
    assert list(table["status"]) == ["ok", "ok"]
    assert rec.camera.mm_per_px == 0.125
    secrets = [str(v) for v in load_design(truth).factors.to_dict().values()] + list(table["statepoint_hash"])
    # balance readings (0.01 g steps) may equal a factor value by chance: numbers are checked in the YAML
    assert_nothing_leaks(out, secrets, numbers_in=(".yaml",))
    measured = subprocess.run([ricecal, "measure", str(out), "--json"], capture_output=True, text=True,
                              timeout=300, stdin=subprocess.DEVNULL)
    assert measured.returncode == 0, measured.stderr
    photos = json.loads(measured.stdout)["photos"]
    got = [p["aor_deg"] for p in photos]
    truth_aor = list(table["aor_deg"])                     # the truth runs' own dump-profile AOR
    run_dirs = [runs_dir / h for h in table["statepoint_hash"]]
    clean = [measure_particles_as_photo(load_finished_run(d).particles, mm_per_px=rec.camera.mm_per_px).aor.aor_deg
             for d in run_dirs]                            # the same camera without imaging noise
    print(f"\nsynth: AOR measured from the recording {np.round(got, 2)}; truth through the noise-free camera "
          f"{np.round(clean, 2)}; truth dump profile {np.round(truth_aor, 2)} "
          f"(fit SE {list(table['aor_stderr_deg'].round(2))}); "
          f"left {[round(p['aor_left_deg'], 2) for p in photos]} vs dump {list(table['aor_left_deg'].round(2))}, "
          f"right {[round(p['aor_right_deg'], 2) for p in photos]} vs dump {list(table['aor_right_deg'].round(2))}")
    for g, c in zip(got, clean):
        assert g == pytest.approx(c, abs=1.5)              # what synth adds: noise, blur, uneven light
    # A 150-grain flank is a staircase of a few grains: its 20-80 % fit moves by up to ~5 deg with the sampling
    # alone (0.42 mm dump bins vs 0.125 mm pixels; this rig's seed 1: dump 24.5 deg, the noise-free photo 22.0,
    # the recording 21.2). The dump AOR is matched within 1.5 deg or two of its fit's standard errors.
    for g, t, se in zip(got, truth_aor, table["aor_stderr_deg"]):
        assert abs(g - t) <= max(1.5, 2.0 * se), (g, t, se)
    rec_obs = observables_from_recording(rec)
    sim_obs = observables_from_runs(run_dirs)              # the simulation measured through the same camera
    df = compare(rec_obs, sim_obs)
    print(df[df["kind"] == "scalar"][["observable", "recorded", "simulated", "residual", "se", "z"]]
          .round(3).to_string(index=False))
    print(df.attrs["summary"])
    assert (df.loc[df["kind"] == "scalar", "z"].abs() < 2.0).all()     # the same piles: nothing differs
    assert (df.loc[df["kind"] == "profile", "residual"].abs() < 0.5).all()  # mm


def test_a_stated_rig_is_what_the_recording_says_and_the_balance_keeps_the_true_fall(tmp_path):
    truth = _truth_yaml(tmp_path, tmp_path / "runs", stated_rig={"outlet_height_mm": 30})
    design = load_design(truth)
    spec = parse_synth(design.extra["synth"], design.source)
    dirs = [_fake_run(tmp_path / "runs" / f"{i:016x}", f"small_pile_hwr_seed{i + 1}.dump", design, s)
            for i, s in enumerate(SECRET_SEEDS)]
    out = tmp_path / "recording"
    write_recording(design, spec, [load_finished_run(d) for d in dirs], out)
    rec = load_recording(out)
    assert rec.rig.outlet_height_mm == 30.0                      # as written down
    first = rec.discharge_curves()[0].pipe(lambda c: c.loc[c["mass_g"] > 0.05, "t_s"].iloc[0])
    assert first <= 0.02 + 0.049 + 0.04                          # the fall is the true 12 mm one (49 ms)
