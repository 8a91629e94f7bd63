"""The committed proof reports (docs/diagnose/<case>/diagnosis.json) say what their recordings
conceal, or honestly that they cannot: never a wrong name.

Each case's concealed physics is written here, from its truth file (campaigns/diagnose/truth-<case>.yaml
or the independent lab's truth.json), as the catalogue candidate that models it, or None when no
candidate does. A case passes when its verdict is one the case allows and a named candidate is the
concealed one. The effects strong enough on the bench rig must be named; the weak ones may end in an
honest "not named" (the reports say why). No simulation runs: the reports are the ones
`make diagnose-proof` and `make diagnose-independent` committed.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs" / "diagnose"

#: verdicts that name nothing: no missing physics, two candidates tied, a name the check recording
#: withdrew, or a misfit the catalogue does not explain
NOT_NAMED = {"none", "ambiguous", "unconfirmed", "unexplained"}

#: case folder -> (candidate that models the concealed physics, or None; verdicts that pass)
CASES = {
    "null": (None, {"none"}),
    # rice-plate friction 0.15: named (a tie with a rough funnel while the base box widened friction_rr to 0.15)
    "plate": ("plate_friction", {"named"}),
    # sjkr 40 kJ/m^3: named with the rules of 2026-12-12; since the base box widens (within Table 3),
    # cohesion fits best but a finer clump is within the noise on the recording and its 7.5 g check
    "moist": ("cohesion", {"named", "ambiguous"}),
    "cohesion": ("cohesion", {"named"} | NOT_NAMED),          # sjkr 20 kJ/m^3: near the rig's noise
    "wall": ("wall_friction", {"named"} | NOT_NAMED),         # funnel and gate 0.9: ties with cohesion
    "drop": (None, NOT_NAMED - {"none"}),                     # outlet 40 mm stated as 20: located, not named
    "broken": ("polydispersity", {"named"} | NOT_NAMED),      # 30 % half grains: absorbed on this rig
    "epsd2": (None, NOT_NAMED),                               # another rolling law: not a candidate
    "independent-null": (None, {"none"}),
    "independent-plate": ("plate_friction", {"named"}),
    "independent-wet": ("cohesion", {"named"}),               # sjkr 80 kJ/m^3, the funnel hangs up
    "independent-cohesion": ("cohesion", {"named"} | NOT_NAMED),
    "independent-wall": ("wall_friction", {"named"} | NOT_NAMED),
    "independent-bouncy": (None, NOT_NAMED),                  # restitution 0.85: not a candidate
}


#: cases whose committed report, made by the current rules, names a wrong candidate: why, until mended
KNOWN_WRONG: dict[str, str] = {}


def test_every_committed_case_has_its_expectation_here():
    committed = {p.parent.name for p in DOCS.glob("*/diagnosis.json")}
    assert committed == set(CASES), f"cases without an expectation: {sorted(committed - set(CASES))}; " \
                                    f"expected but not committed: {sorted(set(CASES) - committed)}"


@pytest.mark.parametrize("case", [pytest.param(c, marks=pytest.mark.xfail(reason=KNOWN_WRONG[c], strict=True))
                                  if c in KNOWN_WRONG else c for c in sorted(CASES)])
def test_a_proof_report_names_the_concealed_physics_or_nothing(case):
    truth, allowed = CASES[case]
    dx = json.loads((DOCS / case / "diagnosis.json").read_text())
    assert dx["verdict"] in allowed, f"{case}: verdict {dx['verdict']!r} ({dx['text'][:200]})"
    if dx["verdict"] == "named":
        assert dx["candidate"] == truth, f"{case}: named {dx['candidate']}, the recording conceals {truth}"
    else:
        assert dx["candidate"] is None


def test_the_index_shows_the_verdict_of_each_report():
    index = (DOCS / "README.md").read_text()
    for case in CASES:
        dx = json.loads((DOCS / case / "diagnosis.json").read_text())
        row = next((ln for ln in index.splitlines() if f"]({case}/diagnosis.md)" in ln), None)
        assert row is not None, f"docs/diagnose/README.md has no row for {case}"
        if dx["verdict"] == "named":
            assert f"**{dx['candidate']}**" in row, row
        if dx["verdict"] == "none":
            assert "no missing physics" in row, row
