"""A recording ricecal did not make (campaigns/independent/lab.py: its own deck, clump, gate,
camera and balance), read by ricecal as a lab's: one small repeat with the real LIGGGHTS.

ricecal must load it (gate unknown, thousand-kernel weight given), find the plate line in a
perspective photo beneath the grains lying round the pile, and measure what the lab's own
plate row gives; its discharge curve, aligned at the first outflow, gives the lab's rate.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import needs_liggghts

LAB = Path(__file__).resolve().parents[1] / "campaigns" / "independent" / "lab.py"


def _lab():
    spec = importlib.util.spec_from_file_location("independent_lab", LAB)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["independent_lab"] = mod
    spec.loader.exec_module(mod)
    return mod


def test_the_lab_imports_nothing_of_ricecal():
    text = LAB.read_text() + (LAB.parent / "lab.lmp").read_text()
    assert "ricecal" not in "".join(ln for ln in text.splitlines() if ln.lstrip().startswith(("import", "from")))
    lab = _lab()
    x, r = lab.clump(6.83, 1.98, 1.70)
    assert len(x) == 5 and r.max() < 1.0                        # not ricecal's 9-sphere clump


@pytest.mark.liggghts
@needs_liggghts
def test_a_recording_made_elsewhere_is_measured_as_its_lab_would(tmp_path):
    from ricecal.diagnose.observables import alignment, observables_from_recording
    from ricecal.measure.photo import measure_photo
    from ricecal.measure.recording import load_recording

    lab = _lab()
    truth = lab.run_case("null", tmp_path / "rec", repeats=1, fill_g=2.4)
    rec = load_recording(tmp_path / "rec")
    assert not rec.gate.known and rec.kernel_mass_mg == pytest.approx(16.9) and alignment(rec) == "first_outflow"
    assert truth["n_clumps"] == round(2400 / 16.9)
    photo = rec.photos[0]
    found = measure_photo(photo, mm_per_px=rec.camera.mm_per_px, grain_thickness_mm=rec.grain.thickness_mm)
    img_rows = 520                                                 # the lab draws the plate at the axis on 0.8 h
    given = measure_photo(photo, mm_per_px=rec.camera.mm_per_px, plate_row_px=0.8 * img_rows)
    assert abs(found.plate_row_px - 0.8 * img_rows) < 3.0, found.plate_source
    assert found.aor.aor_deg == pytest.approx(given.aor.aor_deg, abs=1.5)
    assert found.aor.pile_height_mm == pytest.approx(given.aor.pile_height_mm, abs=0.4)
    obs = observables_from_recording(rec)
    rate = obs.stats["discharge_rate_g_s"].mean
    t, m = np.loadtxt(rec.discharge[0], delimiter=",", skiprows=1, unpack=True)
    assert m[-1] == pytest.approx(2.4, abs=0.2) and 2.0 < rate < 60.0
    assert obs.stats["discharge_start_s"].mean < 0.1              # counted from the first outflow, not the gate
