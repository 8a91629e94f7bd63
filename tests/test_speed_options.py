"""The speed options' bookkeeping: dt_fraction auto, MPI ranks per run (site), the processor grid.

What they do to the physics is measured at scale (docs/measurements.md); here: the numbers they
resolve to, that they are part of a run's identity exactly when they change the run, and that the
launcher starts the command the site asks for.
"""

from __future__ import annotations

import pytest
import yaml

from conftest import CAMPAIGNS, write_design
from ricecal.errors import ConfigError
from ricecal.model.design import load_design
from ricecal.sim.deck import prepare
from ricecal.sim.launcher import Liggghts
from ricecal.sim.runner import prepare_all
from ricecal.sim.site import SiteSettings, load_site
from ricecal.sim.stability import auto_dt_fraction, measured_dt_limit
from ricecal.sim.statepoint import processor_grid, statepoints


def _with_sim(tmp_path, runs=None, **sim):
    tmp_path.mkdir(parents=True, exist_ok=True)
    path = write_design(tmp_path, **({"runs": runs} if runs else {}))
    data = yaml.safe_load(path.read_text())
    data["simulation"] = {**data.get("simulation", {}), **sim}
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return load_design(path)


def test_auto_time_step_is_a_share_of_the_measured_limit_at_each_runs_restitution(tmp_path):
    assert auto_dt_fraction(0.4) == 0.32 and auto_dt_fraction(0.25) == 0.24
    assert all(auto_dt_fraction(e) <= 0.8 * measured_dt_limit(e) + 1e-12 for e in (0.2, 0.33, 0.5, 0.7, 0.9))
    d = _with_sim(tmp_path, runs=[{}, {"restitution_rr": 0.25}, {"restitution_rs": 0.6, "restitution_rr": 0.6}],
                  dt_fraction="auto")
    assert [sp.simulation.dt_fraction for sp in statepoints(d)][::2] == [0.32, 0.24, 0.46]


def test_auto_time_step_has_the_identity_of_the_number_it_resolves_to(tmp_path):
    auto = prepare(statepoints(_with_sim(tmp_path / "a", dt_fraction="auto"))[0], tmp_path / "m")
    fixed = prepare(statepoints(_with_sim(tmp_path / "b", dt_fraction=0.32))[0], tmp_path / "m")
    assert auto.hash == fixed.hash


def test_processor_grid_cuts_through_the_axis():
    assert [processor_grid(n) for n in (1, 2, 3, 4, 6, 8)] == [(1, 1, 1), (1, 2, 1), (1, 3, 1), (2, 2, 1),
                                                                (2, 3, 1), (2, 4, 1)]


def test_a_parallel_run_is_a_state_point_of_its_own_and_a_serial_one_keeps_its_hash(tmp_path):
    d = load_design(CAMPAIGNS / "test-small.yaml")
    serial = prepare_all(statepoints(d), tmp_path)
    same = prepare_all(statepoints(d), tmp_path, (1, 1, 1))
    mpi = prepare_all(statepoints(d), tmp_path, (1, 2, 1))
    assert [p.hash for p in serial] == [p.hash for p in same]
    assert not set(p.hash for p in serial) & set(p.hash for p in mpi)
    assert all(p.identity["statepoint"]["processors"] == [1, 2, 1] for p in mpi)
    assert all("processors" not in p.identity["statepoint"] for p in serial)
    assert "processors      1 2 1" in mpi[0].files["in.deck"].decode()


def test_site_ranks_start_the_mpi_launcher(tmp_path, monkeypatch):
    site = tmp_path / "site.yaml"
    site.write_text("liggghts: liggghts\nranks: 2\nmpirun: [mpiexec, --bind-to, none]\n")
    monkeypatch.setenv("RICECAL_SITE", str(site))
    monkeypatch.delenv("RICECAL_RANKS", raising=False)
    monkeypatch.delenv("RICECAL_WORKERS", raising=False)
    s = load_site()
    assert s.ranks == 2 and s.mpirun == ("mpiexec", "--bind-to", "none")
    eng = Liggghts(s)
    assert eng.processors == (1, 2, 1)
    assert eng._prefix(eng.ranks) == ["mpiexec", "--bind-to", "none", "-np", "2", "liggghts"]
    assert eng._prefix(1) == ["liggghts"]                      # a shared fill runs serially
    assert Liggghts(SiteSettings()).processors == (1, 1, 1)
    monkeypatch.setenv("RICECAL_RANKS", "4")
    assert load_site().ranks == 4


def test_ranks_with_a_launcher_already_in_the_command_is_refused(tmp_path, monkeypatch):
    site = tmp_path / "site.yaml"
    site.write_text("liggghts: mpirun -np 2 liggghts\nranks: 2\n")
    monkeypatch.setenv("RICECAL_SITE", str(site))
    monkeypatch.delenv("RICECAL_RANKS", raising=False)
    with pytest.raises(ConfigError) as err:
        load_site()
    assert err.value.key == "ranks"
