"""`ricecal analyze` on the paper's own tables prints the paper's analysis tables."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from conftest import DATA

# Table 5, HWR: effect, sum of squares, printed p (X2's printed 0.3408 is a misprint of 0.3108)
TABLE5_HWR = {"X1": ("0.706", "2.49", "0.5184"), "X2": ("-1.126", "6.34", "0.3108"),
              "X3": ("1.296", "8.40", "0.2473"), "X4": ("0.104", "0.05", "0.9234"),
              "X5": ("4.946", "122.31", "0.0009**"), "X6": ("14.516", "1053.57", "<0.0001**"),
              "X7": ("-0.084", "0.04", "0.9381"), "X8": ("0.154", "0.12", "0.8868"),
              "X9": ("0.424", "0.90", "0.6962")}


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "ricecal.cli", *args], capture_output=True, text=True, timeout=120)


def test_analyze_table4_prints_table5():
    proc = _cli("analyze", str(DATA / "paper_table4.csv"), "--design", "pb", "--response", "HWR")
    assert proc.returncode == 0, proc.stderr
    rows = {ln.split()[0]: ln.split()[2:] for ln in proc.stdout.splitlines() if ln[:2] in {f"X{i}" for i in range(1, 10)}}
    for sym, expected in TABLE5_HWR.items():
        assert tuple(rows[sym]) == expected, sym


def test_analyze_table8_json_r2():
    proc = _cli("analyze", str(DATA / "paper_table8.csv"), "--design", "ccd", "--response", "HWR", "--json")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    flat = json.dumps(doc)
    assert "0.975" in flat
    r2 = doc.get("r2") or doc.get("r_squared") or doc.get("fit", {}).get("r2")
    assert r2 == pytest.approx(0.9753, abs=5e-5)


def test_analyze_missing_column_is_one_line(tmp_path):
    proc = _cli("analyze", str(DATA / "paper_table4.csv"), "--design", "pb", "--response", "NOPE")
    assert proc.returncode == 2 and "NOPE" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
