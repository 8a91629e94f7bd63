"""ricecal bench-centre: the CCD box's hold on the target's crossing by centre rule (no LIGGGHTS)."""

import subprocess
import sys

import numpy as np
import pytest

from ricecal.calibrate.bench_centre import CASES, PathCase, centre_summary, compare_centres, path_aor


def test_a_path_rises_by_its_step_and_saturates_where_told():
    rng = np.random.default_rng(0)
    flat = PathCase("no scatter", 2.0, 0.0, saturate=1.0)
    assert list(path_aor(flat, 3.0, 6, rng)) == pytest.approx([28.38, 30.38, 32.38, 34.38, 34.38, 34.38])


def test_the_monotone_centre_holds_the_crossing_more_often_on_a_scattered_path():
    table = compare_centres(300, cases=(CASES[1], CASES[3]), seed=3)
    s = centre_summary(table).set_index(["case", "rule"])
    hwr, edem = CASES[1].name, CASES[3].name
    assert s.at[(hwr, "monotone"), "box_holds"] > s.at[(hwr, "least_error"), "box_holds"] + 0.1
    assert s.at[(edem, "monotone"), "box_holds"] > 0.95 and s.at[(edem, "least_error"), "box_holds"] > 0.95
    assert set(table["rule"]) == {"least_error", "monotone"} and (s["paths"] == 300).all()
    # the same paths for both rules
    a, b = (table[table.rule == r]["true_crossing"].to_numpy() for r in ("least_error", "monotone"))
    assert (a == b).all() and ((a >= 2) & (a <= 5)).all()


def test_the_cli_prints_the_table_and_writes_it(tmp_path):
    out = tmp_path / "centre.csv"
    proc = subprocess.run([sys.executable, "-m", "ricecal.cli", "bench-centre", "--realisations", "20", "--out",
                           str(out)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "box holds the crossing" in proc.stdout and "monotone" in proc.stdout
    assert out.read_text().splitlines()[0] == "case,rule,box_holds,centre_nearest,paths"
