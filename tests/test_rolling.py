"""Rolling-friction lever arms (ricecal.model.rolling) and contact.rolling_lever in the deck."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ricecal.model.design import load_design
from ricecal.sim.deck import prepare
from ricecal.errors import ConfigError
from ricecal.model.grain import Clump
from ricecal.paper.compare import variant_of
from ricecal.model.rolling import rolling_levers
from ricecal.sim.statepoint import statepoints

from conftest import write_design

#: The paper's DWR clump as ricecal builds it (7 spheres; centres and radii, mm).
DWR7 = Clump((-1.910490857, -1.273660571, -0.6368302857, 0.0, 0.6368302857, 1.273660571, 1.910490857),
             (0.7470518369, 0.9736744287, 1.087205206, 1.1225, 1.087205206, 0.9736744287, 0.7470518369))


def test_single_sphere_lever_is_its_radius():
    lev = rolling_levers([Clump((0.0,), (1.5,))])
    assert (lev.com_lever_mm, lev.wall_radius_mm, lev.pair_radius_mm) == pytest.approx((1.5, 1.5, 0.75))
    assert (lev.pair_ratio, lev.wall_ratio) == pytest.approx((2.0, 1.0))  # EDEM R against r1 r2 / (r1 + r2)


def test_two_touching_spheres_literal():
    """Unit spheres at x = -1 and 1: a surface point's distance from the origin is sqrt(2 + 2u),
    u uniform on [-1, 1] (Archimedes), so the mean lever is 4/3. The lever's square-root zero at
    the touching point is the quadrature's worst case (a real clump's lever stays > 0)."""
    lev = rolling_levers([Clump((-1.0, 1.0), (1.0, 1.0))])
    assert lev.com_lever_mm == pytest.approx(4.0 / 3.0, rel=1e-4)
    assert (lev.pair_ratio, lev.wall_ratio) == pytest.approx((8.0 / 3.0, 4.0 / 3.0), rel=1e-4)


def test_paper_dwr_clump_against_monte_carlo():
    """Quadrature against uniform random points on the union's exposed surface (independent method)."""
    rng = np.random.default_rng(7)
    c, r = DWR7.centres_xyz_mm, np.array(DWR7.radii_mm)
    n = 400_000
    idx = rng.choice(len(r), size=n, p=r ** 2 / (r ** 2).sum())
    v = rng.normal(size=(n, 3))
    pts = c[idx] + r[idx, None] * v / np.linalg.norm(v, axis=1)[:, None]
    inside = np.linalg.norm(pts[:, None, :] - c[None], axis=2) < r[None] - 1e-12
    inside[np.arange(n), idx] = False
    keep = ~inside.any(axis=1)
    lever, ri = np.linalg.norm(pts[keep], axis=1), r[idx[keep]]  # symmetric clump: centre of mass at 0
    rj = rng.permutation(ri)
    lev = rolling_levers([DWR7])
    assert lev.com_lever_mm == pytest.approx(lever.mean(), rel=3e-3)
    assert lev.pair_radius_mm == pytest.approx((ri * rj / (ri + rj)).mean(), rel=3e-3)
    assert lev.wall_radius_mm == pytest.approx(ri.mean(), rel=3e-3)
    assert lev.pair_ratio == pytest.approx(3.386, abs=2e-3) and lev.wall_ratio == pytest.approx(1.675, abs=2e-3)


def test_a_mixture_weights_templates_by_number_and_area():
    big, small = Clump((0.0,), (2.0,)), Clump((0.0,), (1.0,))
    lev = rolling_levers([big, small], [0.5, 0.5])  # area 4:1, so the big sphere is 80 % of contacts
    assert lev.wall_radius_mm == pytest.approx(0.8 * 2.0 + 0.2 * 1.0)
    pair = 0.64 * 1.0 + 2 * 0.16 * (2.0 / 3.0) + 0.04 * 0.5
    assert lev.pair_radius_mm == pytest.approx(pair)


def test_edem_lever_scales_the_deck_and_changes_the_identity(tmp_path):
    base = load_design(write_design(tmp_path))
    p0 = prepare(statepoints(base)[0], tmp_path / "m")
    assert "rolling_lever" not in p0.identity["statepoint"]["contact"]  # the default keeps old identities
    assert p0.derived.rolling_levers is None and "edem_" not in p0.files["in.deck"].decode()
    edem = load_design(write_design(tmp_path, contact={"rolling_friction": "cdt", "rolling_lever": "edem"}))
    p1 = prepare(statepoints(edem)[0], tmp_path / "m")
    assert p1.hash != p0.hash and p1.identity["statepoint"]["contact"]["rolling_lever"] == "edem"
    lev, f = p1.derived.rolling_levers, p1.statepoint.factors
    deck = p1.files["in.deck"].decode()
    assert f"variable rolling_rr      equal {float(f'{lev.pair_ratio * f.rolling_rr:.6g}')}" in deck
    assert f"variable rolling_rs      equal {float(f'{lev.wall_ratio * f.rolling_rs:.6g}')}" in deck
    assert f"variable edem_rolling_rr equal {f.rolling_rr}" in deck
    assert variant_of(edem).startswith("EDEM rolling lever")


def test_bad_rolling_lever_names_the_key(tmp_path):
    with pytest.raises(ConfigError) as err:
        load_design(write_design(tmp_path, contact={"rolling_lever": "centre"}))
    assert err.value.key == "contact.rolling_lever" and "edem" in str(err.value)


def test_pile_levers_literal():
    """A 3-sphere rod lying on the plate and a sphere beside its middle, all 0.1 mm deep."""
    from ricecal.errors import InputError
    from ricecal.model.particles import Particles
    from ricecal.model.rolling import pile_levers

    mm = 1e-3
    pos = np.array([[-2.0, 0, 0.9], [0.0, 0, 0.9], [2.0, 0, 0.9], [0.0, 1.9, 0.9]]) * mm
    p = Particles(pos, np.full(4, 1.0 * mm), mol=np.array([1, 1, 1, 2]))
    lev = pile_levers(p)
    assert (lev.n_pair, lev.n_plate) == (1, 4)                      # the rod's own spheres do not count
    # the pair's contact point is 0.95 mm from both centres; r_eff = 0.5 mm
    assert lev.pair_ratio == pytest.approx(0.95 / 0.5) and lev.pair_ratio_force == pytest.approx(0.95 / 0.5)
    plate = (2 * math.hypot(2.0, 0.9) + 0.9 + 0.9) / 4              # ends, middle, the lone sphere; r = 1 mm
    assert lev.plate_ratio == pytest.approx(plate) and lev.plate_ratio_force == pytest.approx(plate)
    with pytest.raises(InputError, match="no `mol` column"):
        pile_levers(Particles(pos, np.full(4, 1.0 * mm)))
