"""A bad design gives one line naming the key and exits 2 (no LIGGGHTS needed)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from conftest import write_design


def _run(*args):
    return subprocess.run([sys.executable, "-m", "ricecal.cli", *args], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("overrides,needle", [
    ({"factors": {"friction_rr": -1}}, "factors.friction_rr"),
    ({"factors": {"frictoin_rr": 0.5}}, "factors.frictoin_rr"),
    ({"fill_mass_g": "forty"}, "fill_mass_g"),
    ({"rig": {"outlet_diameter_mm": 0}}, "rig.outlet_diameter_mm"),
    ({"contact": {"rolling_friction": "epsd9"}}, "contact.rolling_friction"),
    ({"seeds": [1, 1]}, "seeds"),
    ({"liggghts": "mpirun liggghts"}, "liggghts"),       # launch settings are site settings, never design keys
])
def test_bad_design_one_line_exit_2(tmp_path, overrides, needle):
    proc = _run("run", str(write_design(tmp_path, **overrides)))
    assert proc.returncode == 2
    err = proc.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("ricecal: ") and needle in err[0]
    assert "Traceback" not in proc.stderr


def test_debug_shows_the_traceback(tmp_path):
    proc = _run("--debug", "run", str(write_design(tmp_path, factors={"friction_rr": -1})))
    assert proc.returncode != 0 and "Traceback" in proc.stderr


def test_missing_and_malformed_design(tmp_path):
    proc = _run("run", str(tmp_path / "nope.yaml"))
    assert proc.returncode == 2 and "design file not found" in proc.stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nsample: [unclosed\n")
    proc = _run("run", str(bad))
    assert proc.returncode == 2 and "malformed YAML at line" in proc.stderr


def test_dry_run_renders_decks_and_runs_nothing(tmp_path):
    proc = _run("run", str(write_design(tmp_path)), "--dry-run")
    assert proc.returncode == 0, proc.stderr
    decks = list((tmp_path / "out").glob("*/in.deck"))
    assert len(decks) == 2
    assert not list((tmp_path / "out").glob("*/result.json"))
    assert not list((tmp_path / "out").glob("*/log.liggghts"))


def test_too_few_spheres_for_the_grain_names_the_key(tmp_path):
    sample = {"label": "HWR", "grain": {"length_mm": 6.83, "width_mm": 1.98, "thickness_mm": 1.70},
              "spheres_per_grain": 3}
    proc = _run("run", str(write_design(tmp_path, sample=sample)))
    assert proc.returncode == 2 and "sample.spheres_per_grain" in proc.stderr
