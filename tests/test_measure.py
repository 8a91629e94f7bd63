"""`ricecal measure` on photos and recordings, the recording schema, and the simulated
pile measured through the photo path (no LIGGGHTS run needed: real dumps are committed)."""

from __future__ import annotations

import json
import subprocess
import sys

import cv2
import numpy as np
import pytest
import yaml

from conftest import DATA
from ricecal.errors import ConfigError, InputError
from ricecal.measure.photos import measure_particles_as_photo
from ricecal.measure.profile import measure_aor, read_dump
from ricecal.measure.recording import load_recording
from ricecal.measure.synthphoto import synth_pile_photo

ANGLES = (33.0, 35.0, 37.0)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "ricecal.cli", *args], capture_output=True, text=True, timeout=300)


def _recording(tmp_path, n=3, **extra):
    (tmp_path / "photos").mkdir()
    names = []
    for i, ang in enumerate(ANGLES[:n]):
        img, _ = synth_pile_photo(ang, seed=i, noise_sigma=6, gradient=0.3, jpeg_quality=60, tilt_deg=2.0)
        name = f"photos/repeat{i + 1}.png"
        cv2.imwrite(str(tmp_path / name), img)
        names.append(name)
    doc = {"sample": "HWR", "grain": {"length_mm": 6.83, "width_mm": 1.98, "thickness_mm": 1.70},
           "fill_mass_g": 40.0, "rig": {"outlet_diameter_mm": 15, "tube_length_mm": 50, "outlet_height_mm": 50},
           "camera": {"view": "front", "mm_per_px": 0.25}, "photos": names, "measured_aor_deg": 35.0}
    doc.update(extra)
    (tmp_path / "recording.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    return tmp_path


def test_measure_recording_folder_prints_per_photo_and_mean_and_writes_annotations(tmp_path):
    rec = _recording(tmp_path)
    proc = _cli("measure", str(rec))
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert sum(ln.startswith("repeat") for ln in lines) == 3
    mean_line = next(ln for ln in lines if ln.startswith("mean over 3 photo(s)"))
    mean = float(mean_line.split(":")[1].split()[0])
    assert mean == pytest.approx(sum(ANGLES) / 3, abs=0.5)
    assert "lab reported 35.00 deg" in proc.stdout
    for i in (1, 2, 3):
        assert (rec / "annotated" / f"repeat{i}.aor.png").is_file()


def test_measure_photos_json(tmp_path):
    img, truth = synth_pile_photo(40.0, seed=3)
    p = tmp_path / "pile.png"
    cv2.imwrite(str(p), img)
    proc = _cli("measure", str(p), "--mm-per-px", "0.25", "--json")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["photos"][0]["aor_deg"] == pytest.approx(40.0, abs=0.5)
    assert (tmp_path / "pile.aor.png").is_file()


@pytest.mark.parametrize("change,needle", [
    ({"photos": ["photos/missing.png"]}, "photos[0]"),
    ({"colour": "red"}, "colour"),
    ({"camera": {"mm_per_px": -1}}, "camera.mm_per_px"),
    ({"fill_mass_g": "a lot"}, "fill_mass_g"),
    ({"camera": {"view": "top"}}, "camera.view"),
])
def test_bad_recording_is_one_line_exit_2(tmp_path, change, needle):
    rec = _recording(tmp_path, n=1, **change)
    proc = _cli("measure", str(rec))
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and needle in proc.stderr


def test_recording_that_contradicts_its_files(tmp_path):
    rec = _recording(tmp_path, n=2)
    (rec / "d1.csv").write_text("t_s,mass_g\n0,0\n1,20\n2,41\n")
    (rec / "d2.csv").write_text("t_s,mass_g\n0,0\n1,30\n2,80\n")       # 80 g out of a 40 g fill
    doc = yaml.safe_load((rec / "recording.yaml").read_text())
    doc["discharge"] = ["d1.csv"]                                         # one curve for two photos
    (rec / "recording.yaml").write_text(yaml.safe_dump(doc))
    with pytest.raises(ConfigError, match="discharge"):
        load_recording(rec)
    doc["discharge"] = ["d1.csv", "d2.csv"]
    (rec / "recording.yaml").write_text(yaml.safe_dump(doc))
    with pytest.raises(ConfigError, match="contradicts"):
        load_recording(rec)
    doc["discharge"] = ["d1.csv", "d1.csv"]
    (rec / "recording.yaml").write_text(yaml.safe_dump(doc))
    r = load_recording(rec)
    assert [len(c) for c in r.discharge_curves()] == [3, 3]


def test_recording_made_elsewhere_with_grains_csv_and_optional_keys_left_out(tmp_path):
    rec = _recording(tmp_path, n=1, grain=None)
    doc = yaml.safe_load((rec / "recording.yaml").read_text())
    doc.pop("grain")
    doc.pop("measured_aor_deg")
    (rec / "grains.csv").write_text((DATA / "grains_hwr.csv").read_text())
    doc["grains_csv"] = "grains.csv"
    (rec / "recording.yaml").write_text(yaml.safe_dump(doc))
    r = load_recording(rec / "recording.yaml")
    assert r.rig.cone_half_angle_deg == 30.0 and r.measured_aor_deg is None
    assert 6.0 < r.grain.length_mm < 7.5


def test_no_recording_yaml(tmp_path):
    with pytest.raises(InputError, match="recording.yaml"):
        load_recording(tmp_path)


@pytest.mark.parametrize("name", ["small_pile_hwr_seed1.dump", "small_pile_hwr_seed2.dump"])
def test_simulated_pile_dump_profile_and_rendered_photo_agree_within_1_degree(name):
    # final.dump of real LIGGGHTS runs of campaigns/test-small.yaml (147 HWR clumps)
    particles = read_dump(DATA / name)
    dump_aor = measure_aor(particles, "front")
    photo = measure_particles_as_photo(particles, mm_per_px=0.125)
    assert photo.aor.aor_deg == pytest.approx(dump_aor.aor_deg, abs=1.0)
    assert photo.aor.pile_height_mm == pytest.approx(dump_aor.pile_height_mm, abs=0.5)


# ---------------------------------------------------------------- what a lab knows: gate, kernel mass
def test_gate_and_kernel_mass_in_the_recording_schema(tmp_path):
    def sub(name):
        (tmp_path / name).mkdir()
        return tmp_path / name
    rec = load_recording(_recording(sub("a"), n=1))
    assert not rec.gate.known and rec.thousand_kernel_weight_g is None and rec.kernel_mass_mg is None
    r2 = load_recording(_recording(sub("b"), n=1, gate={"opening_s": 0.06}, thousand_kernel_weight_g=18.5))
    assert r2.gate.known and r2.gate.opening_s == 0.06 and r2.kernel_mass_mg == 18.5
    assert not load_recording(_recording(sub("c"), n=1, gate="unknown")).gate.known
    for i, (extra, key) in enumerate([({"gate": {"speed_mm_s": 500}}, "gate.speed_mm_s"),
                                      ({"gate": {}}, "gate.opening_s"), ({"gate": "fast"}, "gate"),
                                      ({"gate": {"opening_s": -1}}, "gate.opening_s"),
                                      ({"thousand_kernel_weight_g": 0}, "thousand_kernel_weight_g")]):
        with pytest.raises(ConfigError) as err:
            load_recording(_recording(sub(f"bad{i}"), n=1, **extra))
        assert err.value.key == key


def test_what_the_balance_weighs_in_the_recording_schema(tmp_path):
    def sub(name):
        (tmp_path / name).mkdir()
        return tmp_path / name
    plain = load_recording(_recording(sub("a"), n=1))
    assert plain.balance.weighs == "outflow" and not plain.balance.stated
    plate = load_recording(_recording(sub("b"), n=1, balance={"weighs": "plate"}))
    assert plate.balance.weighs == "plate" and plate.balance.stated
    said = load_recording(_recording(sub("c"), n=1, balance={"weighs": "outflow"}))
    assert said.balance.weighs == "outflow" and said.balance.stated
    for i, (extra, key) in enumerate([({"balance": "plate"}, "balance"), ({"balance": {"weighs": "pan"}}, "balance.weighs"),
                                      ({"balance": {"radius_mm": 60}}, "balance.radius_mm")]):
        with pytest.raises(ConfigError) as err:
            load_recording(_recording(sub(f"bad{i}"), n=1, **extra))
        assert err.value.key == key


def test_a_balance_under_the_plate_misses_the_grains_that_left_the_box(tmp_path):
    from ricecal.measure.discharge import read_sim_discharge

    # 10 grains of 2 spheres (20 spheres), 0.02 g each; the gate opens at t = 0.1 s; by the end 2
    # grains (4 spheres) have rolled off the plate and out of the box
    rows = [(0.0, 20, 20), (0.1, 20, 20), (0.2, 12, 20), (0.3, 4, 18), (0.4, 0, 16), (0.5, 0, 16)]
    path = tmp_path / "discharge.txt"
    path.write_text("t_s n_funnel_spheres n_spheres ke_per_grain_J\n" + "".join(f"{t} {a} {b} 0\n" for t, a, b in rows))
    out = read_sim_discharge(path, 0.1, 20, 2, 0.02)
    plate = read_sim_discharge(path, 0.1, 20, 2, 0.02, weighs="plate")
    assert out.mass_g.tolist() == pytest.approx([0.0, 0.08, 0.16, 0.2, 0.2])
    assert plate.mass_g.tolist() == pytest.approx([0.0, 0.08, 0.14, 0.16, 0.16])
    assert plate.t_s.tolist() == out.t_s.tolist()
    (tmp_path / "old.txt").write_text("t_s n_funnel_spheres\n0.1 20\n0.2 10\n")
    assert read_sim_discharge(tmp_path / "old.txt", 0.1, 20, 2, 0.02).mass_g[-1] == pytest.approx(0.1)
    with pytest.raises(InputError, match="n_spheres"):
        read_sim_discharge(tmp_path / "old.txt", 0.1, 20, 2, 0.02, weighs="plate")
    with pytest.raises(InputError, match="weighs"):
        read_sim_discharge(path, 0.1, 20, 2, 0.02, weighs="pan")


def test_curves_aligned_at_the_first_outflow_lose_the_gate_delay():
    from ricecal.measure.discharge import DischargeCurve, aligned_at_first_outflow, discharge_metrics

    t = np.round(np.arange(0, 1.5, 0.01), 6)
    flow = lambda t0: np.clip(20 * (t - t0), 0, 10)                         # noqa: E731  20 g/s, 10 g
    early, late = DischargeCurve(t, flow(0.05), "fast gate"), DischargeCurve(t, flow(0.12), "slow gate")
    a, b = discharge_metrics(early), discharge_metrics(late)
    assert b["discharge_start_s"] - a["discharge_start_s"] == pytest.approx(0.07, abs=1e-6)
    aa, bb = (discharge_metrics(aligned_at_first_outflow(c)) for c in (early, late))
    for k in ("discharge_start_s", "discharge_end_s", "discharge_rate_g_s"):
        assert aa[k] == pytest.approx(bb[k], abs=1e-6), k
    assert aa["discharge_start_s"] == pytest.approx((0.05 - 0.01) * 10 / 20)   # 1 % -> 5 % of 10 g at 20 g/s
    assert aa["discharge_rate_g_s"] == pytest.approx(a["discharge_rate_g_s"])
