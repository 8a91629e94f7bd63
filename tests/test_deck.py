"""Deck rendering: named factors, units, safety, time step — no LIGGGHTS needed."""

from __future__ import annotations

import math
import re

import pytest

from ricecal.config import load_design
from ricecal.deck import deck_value, derive, liggghts_seeds, prepare, rayleigh_time
from ricecal.errors import ConfigError, DeckError
from ricecal.factors import FACTOR_TABLE, Factors
from ricecal.statepoint import statepoints

from conftest import CAMPAIGNS, write_design


def _deck(tmp_path, **overrides) -> tuple[str, object]:
    design = load_design(write_design(tmp_path, **overrides))
    prep = prepare(statepoints(design)[0], tmp_path / "meshes")
    return prep.files["in.deck"].decode(), prep


def test_nine_factors_are_named_variables_at_the_top(tmp_path):
    deck, _ = _deck(tmp_path)
    lines = [ln for ln in deck.splitlines() if ln.startswith("variable ")]
    first_nine = [ln.split()[1] for ln in lines[:9]]
    assert first_nine == ["poisson_ratio", "density_kg_m3", "shear_modulus", "restitution_rr", "friction_rr",
                          "rolling_rr", "restitution_rs", "friction_rs", "rolling_rs"]
    # no other command before the factor block
    before = deck.split("variable poisson_ratio")[0]
    assert all(ln.startswith("#") or not ln.strip() for ln in before.splitlines())


def test_values_units_and_youngs_modulus(tmp_path):
    deck, prep = _deck(tmp_path, factors={"shear_modulus_mpa": 2.0, "poisson_ratio": 0.25, "friction_rr": 0.55})
    assert re.search(r"^variable shear_modulus\s+equal 2000000\.0$", deck, re.M)
    assert re.search(r"^variable friction_rr\s+equal 0\.55$", deck, re.M)
    assert "variable youngs_rice     equal 2*${shear_modulus}*(1+${poisson_ratio})" in deck
    # rice is type 1 and steel type 2: two atom types, peratomtype pairs of 2
    assert "create_box      2 domain" in deck
    assert "atom_type 1" in deck and "type 2 scale 0.001" in deck
    assert "rolling_friction cdt" in deck


def test_epsd2_option(tmp_path):
    deck, _ = _deck(tmp_path, contact={"rolling_friction": "epsd2"})
    assert "rolling_friction epsd2" in deck and "cdt" not in deck.replace("# ", "")


def test_fill_mass_sets_number_of_clumps(tmp_path):
    design = load_design(write_design(tmp_path, fill_mass_g=40.0))
    d = derive(statepoints(design)[0])
    assert d.n_clumps == round(40e-3 / d.grain_mass_kg)
    assert 2000 < d.n_clumps < 2700  # ~16 mg grains


def test_time_step_from_rayleigh_time_is_recorded(tmp_path):
    deck, prep = _deck(tmp_path, simulation={"dt_fraction": 0.2})
    d = prep.derived
    f = Factors(friction_rr=0.8, rolling_rr=0.3, friction_rs=0.55, rolling_rs=0.3)
    t_r = rayleigh_time(min(d.clump.radii_mm) * 1e-3, f.density_kg_m3, f.shear_modulus_pa, f.poisson_ratio)
    assert d.rayleigh_time_s == pytest.approx(t_r)
    assert d.dt_s == pytest.approx(0.2 * t_r, rel=1e-2)
    assert "0.2 x Rayleigh time" in deck


def test_rendering_is_deterministic_and_hash_changes_with_physics(tmp_path):
    a, pa = _deck(tmp_path)
    b, pb = _deck(tmp_path)
    assert a == b and pa.hash == pb.hash
    c, pc = _deck(tmp_path, factors={"friction_rr": 0.81})
    assert pc.hash != pa.hash


@pytest.mark.parametrize("bad", ["0.5\nshell rm -rf /", "${x}", "1 & run 10", "a b", "#", "'q'", '"q"',
                                 float("nan"), float("inf"), None, True, "-x"])
def test_deck_value_refuses_anything_that_could_add_a_command(bad):
    with pytest.raises(DeckError):
        deck_value(bad)


def test_deck_value_accepts_numbers_and_tokens():
    assert deck_value(3) == "3" and deck_value(0.5) == "0.5" and deck_value("cdt") == "cdt"
    assert deck_value(-0.5) == "-0.5" and deck_value("funnel.stl") == "funnel.stl"


@pytest.mark.parametrize("key,value", [("restitution_rr", 0.0), ("restitution_rr", 1.2), ("friction_rr", -0.1),
                                       ("rolling_rs", -1e-3), ("poisson_ratio", 0.5), ("density_kg_m3", "1450"),
                                       ("shear_modulus_mpa", 0.0)])
def test_out_of_range_factor_is_refused_at_load_naming_the_key(tmp_path, key, value):
    with pytest.raises(ConfigError) as err:
        load_design(write_design(tmp_path, factors={key: value}))
    assert f"factors.{key}" in str(err.value)


def test_restitution_of_one_is_allowed(tmp_path):
    load_design(write_design(tmp_path, factors={"restitution_rr": 1.0}))


def test_liggghts_seeds_are_distinct_primes_above_10000():
    seen = set()
    for s in range(5):
        ps = liggghts_seeds(s)
        assert all(p > 10000 and all(p % q for q in range(2, int(math.isqrt(p)) + 1)) for p in ps)
        assert not seen & set(ps)
        seen |= set(ps)


def test_factor_table_defaults_are_table3_means():
    f = Factors()
    for info in FACTOR_TABLE:
        assert getattr(f, info.key) == pytest.approx((info.low + info.high) / 2)


def test_full_scale_campaigns_render(tmp_path):
    for name in ("single-hwr.yaml", "single-dwr.yaml"):
        design = load_design(CAMPAIGNS / name)
        assert design.fill_mass_g == 40.0 and design.rig.outlet_diameter_mm == 15.0
        assert design.rig.outlet_height_mm == 50.0 and design.rig.tube_length_mm == 50.0
        prep = prepare(statepoints(design)[0], tmp_path / "m")
        assert prep.derived.n_clumps > 1500


def test_plate_coefficients_make_a_third_atom_type(tmp_path):
    deck, prep = _deck(tmp_path, contact={"rolling_friction": "cdt", "plate_friction": 0.2})
    assert "create_box      3 domain" in deck and "primitive type 3 zplane 0.0" in deck
    assert "variable friction_rp     equal 0.2" in deck
    assert f"variable rolling_rp      equal {prep.statepoint.factors.rolling_rs}" in deck   # not given: X9
    assert "coefficientFriction peratomtypepair 3 ${friction_rr} ${friction_rs} ${friction_rp}" in deck
    assert "peratomtype ${youngs_rice} ${youngs_steel} ${youngs_steel}" in deck


def test_unused_optional_contact_terms_leave_the_identity_alone(tmp_path):
    base, p0 = _deck(tmp_path)
    assert "create_box      2 domain" in base and "primitive type 2 zplane 0.0" in base and "_rp " not in base
    assert "plate_friction" not in p0.identity["statepoint"]["contact"]
    _, p1 = _deck(tmp_path, contact={"rolling_friction": "cdt", "plate_restitution": 0.3})
    assert p1.hash != p0.hash and p1.identity["statepoint"]["contact"]["plate_restitution"] == 0.3


def test_cohesion_keyword_comes_before_rolling_friction(tmp_path):
    deck, _ = _deck(tmp_path, contact={"rolling_friction": "cdt", "cohesion": "sjkr",
                                       "cohesion_energy_density_rr": 2e4, "cohesion_energy_density_rs": 1e4})
    for line in deck.splitlines():
        if line.startswith(("pair_style", "fix plate_wall")):
            assert line.index("cohesion sjkr") < line.index("rolling_friction cdt"), line


@pytest.mark.parametrize("value", [-0.1, 3.0, "rough", True])
def test_bad_plate_friction_names_the_key(tmp_path, value):
    with pytest.raises(ConfigError) as err:
        load_design(write_design(tmp_path, contact={"plate_friction": value}))
    assert err.value.key == "contact.plate_friction"
