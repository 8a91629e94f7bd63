"""The launcher runs the real LIGGGHTS and measures what a run cost: its wall time, its CPU time
(the core-seconds the calibration records count) and a time limit that kills it."""

from __future__ import annotations

import pytest

from conftest import needs_liggghts
from ricecal.sim.launcher import Liggghts
from ricecal.sim.site import SiteSettings

#: One atom in a box, stepped n times: a deck that only costs CPU.
DECK = """atom_style sphere
atom_modify map array sort 0 0.0
boundary f f f
units si
region reg block 0 0.01 0 0.01 0 0.01 units box
create_box 1 reg
create_atoms 1 single 0.005 0.005 0.005 units box
neighbor 0.001 bin
timestep 1e-6
run {n}
"""

pytestmark = [pytest.mark.liggghts, needs_liggghts]


def test_a_run_reports_its_cpu_time_beside_its_wall_time(tmp_path):
    (tmp_path / "in.t").write_text(DECK.format(n=3_000_000))
    res = Liggghts(SiteSettings()).run(tmp_path, "in.t", timeout_s=300)
    assert res.ok and not res.timed_out, res.screen_tail
    assert res.cpu_time_s is not None and res.cpu_time_s > 0.05       # it stepped 3 million times
    assert res.cpu_time_s <= res.wall_time_s + 0.05                    # one process, one core at most


def test_a_run_past_its_time_limit_is_killed_and_said_so(tmp_path):
    (tmp_path / "in.t").write_text(DECK.format(n=2_000_000_000))
    res = Liggghts(SiteSettings()).run(tmp_path, "in.t", timeout_s=1.0)
    assert res.timed_out and res.returncode is None and not res.ok
    assert res.wall_time_s < 30
