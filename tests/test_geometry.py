"""Tests of ricecal.model.rig: rig parameters, funnel/gate STL meshes, measure-back."""

from __future__ import annotations

import dataclasses
import math
import re
import subprocess
import sys

import numpy as np
import pytest

from ricecal.errors import ConfigError, InputError
from ricecal.model.rig import (
    GATE_GAP_MM,
    RigMeshes,
    RigSpec,
    funnel_mesh,
    gate_mesh,
    measure_stl,
    write_rig_meshes,
)

REL = 0.005  # measured values must match the configured ones within 0.5 %

OTHER = dict(
    outlet_diameter_mm=20.0,
    tube_length_mm=30.0,
    outlet_height_mm=80.0,
    cone_half_angle_deg=45.0,
    top_diameter_mm=120.0,
    plate_radius_mm=150.0,
    n_segments=64,
)


@pytest.fixture(scope="module")
def default_files(tmp_path_factory):
    return write_rig_meshes(RigSpec(), tmp_path_factory.mktemp("meshes"))


def _check_funnel(rig: RigSpec, m: dict) -> None:
    assert m["ok"], m["problems"]
    assert m["kind"] == "funnel"
    assert m["n_boundary_loops"] == 2
    assert m["max_triangles_per_edge"] <= 2
    assert m["n_zero_area_triangles"] == 0
    assert m["n_duplicate_triangles"] == 0
    assert m["consistently_oriented"]
    assert m["n_components"] == 1
    assert m["normal_orientation"] == "inward"
    assert m["outlet_diameter_mm"] == pytest.approx(rig.outlet_diameter_mm, rel=REL)
    assert m["tube_length_mm"] == pytest.approx(rig.tube_length_mm, rel=REL)
    assert m["outlet_height_mm"] == pytest.approx(rig.outlet_height_mm, rel=REL)
    assert m["top_diameter_mm"] == pytest.approx(rig.top_diameter_mm, rel=REL)
    assert m["cone_half_angle_deg"] == pytest.approx(rig.cone_half_angle_deg, rel=REL)
    assert m["cone_half_angle_spread_deg"] < 1e-3
    assert m["funnel_top_z_mm"] == pytest.approx(rig.funnel_top_z_mm, rel=REL)
    assert m["cone_height_mm"] == pytest.approx(rig.cone_height_mm, rel=REL)
    # LIGGGHTS warns below 0.5 deg; our triangles are far from that
    assert m["min_angle_deg"] > 15.0


# ---- RigSpec ---------------------------------------------------------------------------


def test_defaults_are_the_paper_rig():
    rig = RigSpec()
    assert (rig.outlet_diameter_mm, rig.tube_length_mm, rig.outlet_height_mm) == (15.0, 50.0, 50.0)
    assert (rig.cone_half_angle_deg, rig.top_diameter_mm, rig.plate_radius_mm) == (30.0, 80.0, 100.0)
    assert rig.n_segments == 48 and rig.plate == "stainless_steel"


def test_derived_properties():
    rig = RigSpec()
    h = 32.5 / math.tan(math.radians(30.0))
    assert rig.cone_height_mm == pytest.approx(h)
    assert rig.outlet_z_mm == 50.0
    assert rig.tube_top_z_mm == 100.0
    assert rig.funnel_top_z_mm == pytest.approx(100.0 + h)
    tube = math.pi * 7.5**2 * 50.0
    frustum = math.pi * h / 3.0 * (7.5**2 + 7.5 * 40.0 + 40.0**2)
    assert rig.funnel_volume_mm3 == pytest.approx(tube + frustum)
    # 40 g of white rice (bulk ~ 0.8 g/cm^3, 50 cm^3) fits
    assert rig.funnel_volume_mm3 > 50_000.0
    assert rig.gate_z_mm == pytest.approx(50.0 - GATE_GAP_MM)


def test_from_mapping_defaults_and_values():
    assert RigSpec.from_mapping(None) == RigSpec()
    assert RigSpec.from_mapping({}) == RigSpec()
    rig = RigSpec.from_mapping({"outlet_diameter_mm": 15, "plate": "stainless_steel", "n_segments": 32})
    assert rig.outlet_diameter_mm == 15.0 and isinstance(rig.outlet_diameter_mm, float)
    assert rig.n_segments == 32
    assert RigSpec.from_mapping(RigSpec(**OTHER).as_dict()) == RigSpec(**OTHER)
    # ints and floats give the same rig and the same mesh hash
    assert RigSpec.from_mapping({"tube_length_mm": 50}).mesh_hash == RigSpec().mesh_hash


@pytest.mark.parametrize(
    "mapping, key",
    [
        ({"outlet_diameter": 15.0}, "rig.outlet_diameter"),
        ({"outlet_diameter_mm": 0.0}, "rig.outlet_diameter_mm"),
        ({"outlet_diameter_mm": -3.0}, "rig.outlet_diameter_mm"),
        ({"tube_length_mm": "50"}, "rig.tube_length_mm"),
        ({"outlet_height_mm": float("nan")}, "rig.outlet_height_mm"),
        ({"outlet_height_mm": True}, "rig.outlet_height_mm"),
        ({"cone_half_angle_deg": 4.9}, "rig.cone_half_angle_deg"),
        ({"cone_half_angle_deg": 80.5}, "rig.cone_half_angle_deg"),
        ({"top_diameter_mm": 15.0}, "rig.top_diameter_mm"),
        ({"top_diameter_mm": 10.0}, "rig.top_diameter_mm"),
        ({"plate_radius_mm": 30.0}, "rig.plate_radius_mm"),
        ({"n_segments": 4}, "rig.n_segments"),
        ({"n_segments": 48.0}, "rig.n_segments"),
        ({"n_segments": 1000}, "rig.n_segments"),
        ({"plate": "glass"}, "rig.plate"),
    ],
)
def test_validation_names_the_key(mapping, key):
    with pytest.raises(ConfigError) as info:
        RigSpec.from_mapping(mapping, source="design.yaml")
    assert info.value.key == key
    assert key in str(info.value) and "design.yaml" in str(info.value)


def test_from_mapping_rejects_non_mapping():
    with pytest.raises(ConfigError) as info:
        RigSpec.from_mapping([1, 2])
    assert info.value.key == "rig"


def test_direct_construction_validates():
    with pytest.raises(ConfigError) as info:
        RigSpec(cone_half_angle_deg=90.0)
    assert info.value.key == "rig.cone_half_angle_deg"


def test_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        RigSpec().outlet_diameter_mm = 10.0  # type: ignore[misc]


# ---- meshes ------------------------------------------------------------------------------


@pytest.mark.parametrize("rig", [RigSpec(), RigSpec(**OTHER)], ids=["default", "other"])
def test_funnel_mesh_in_memory(rig):
    mesh = funnel_mesh(rig)
    pts = mesh.points
    tris = mesh.cells_dict["triangle"]
    # welded: no two points coincide; every point used
    assert len(np.unique(np.round(pts, 4), axis=0)) == len(pts)
    assert set(np.unique(tris)) == set(range(len(pts)))
    # inward normals: toward the axis, and upward (+sin a) on the cone
    p = pts[tris]
    nrm = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    nrm /= np.linalg.norm(nrm, axis=1)[:, None]
    c = p.mean(axis=1)
    assert np.all(nrm[:, 0] * c[:, 0] + nrm[:, 1] * c[:, 1] < 0)
    assert np.all(nrm[:, 2] > -1e-6)
    # stored facet normals agree with the winding
    assert np.allclose(mesh.cell_data["facet_normals"][0], nrm, atol=1e-5)
    # funnel within the plate radius (simulation box) and above the plate
    assert np.hypot(pts[:, 0], pts[:, 1]).max() < rig.plate_radius_mm
    assert pts[:, 2].min() == pytest.approx(rig.outlet_z_mm)


@pytest.mark.parametrize("rig", [RigSpec(), RigSpec(**OTHER)], ids=["default", "other"])
def test_write_and_measure_funnel(rig, tmp_path):
    files = write_rig_meshes(rig, tmp_path)
    _check_funnel(rig, measure_stl(files.funnel_path))


def test_default_rig_measures_back(default_files):
    rig = RigSpec()
    m = measure_stl(default_files.funnel_path)
    _check_funnel(rig, m)
    assert m["outlet_diameter_mm"] == pytest.approx(15.0, rel=REL)
    assert m["tube_length_mm"] == pytest.approx(50.0, rel=REL)
    assert m["outlet_height_mm"] == pytest.approx(50.0, rel=REL)
    # the *inscribed* (flat-to-flat) diameter is the nominal one; corners lie further out
    outlet_loop = m["boundary_loops"][0]
    assert outlet_loop["circumscribed_diameter_mm"] == pytest.approx(15.0 / math.cos(math.pi / 48), rel=1e-5)
    assert outlet_loop["n_edges"] == 48


@pytest.mark.parametrize("rig", [RigSpec(), RigSpec(**OTHER)], ids=["default", "other"])
def test_gate_below_and_covering_outlet(rig, tmp_path):
    files = write_rig_meshes(rig, tmp_path)
    g = measure_stl(files.gate_path)
    f = measure_stl(files.funnel_path)
    assert g["ok"], g["problems"]
    assert g["kind"] == "gate" and g["n_boundary_loops"] == 1
    assert g["normal_orientation"] == "up"
    assert g["z_mm"] == pytest.approx(f["outlet_height_mm"] - GATE_GAP_MM, abs=1e-6)
    assert g["z_mm"] < f["outlet_height_mm"]
    # the gate's inscribed circle covers the outlet's circumscribed circle (its corners)
    outlet = f["boundary_loops"][0]
    assert g["diameter_mm"] > outlet["circumscribed_diameter_mm"]
    mesh = gate_mesh(rig)
    assert np.allclose(mesh.points[:, 2], rig.gate_z_mm)


def test_file_names_and_hashes(default_files, tmp_path):
    assert isinstance(default_files, RigMeshes)
    h = RigSpec().mesh_hash
    assert len(h) == 12 and all(ch in "0123456789abcdef" for ch in h)
    assert default_files.funnel_path.name == f"funnel-{h}.stl"
    assert default_files.gate_path.name == f"gate-{h}.stl"
    import hashlib

    assert hashlib.sha256(default_files.funnel_path.read_bytes()).hexdigest() == default_files.funnel_sha256
    assert hashlib.sha256(default_files.gate_path.read_bytes()).hexdigest() == default_files.gate_sha256
    # no temporary files left behind
    assert sorted(p.name for p in default_files.funnel_path.parent.iterdir()) == sorted(
        [default_files.funnel_path.name, default_files.gate_path.name]
    )


def test_deterministic_bytes(default_files, tmp_path):
    again = write_rig_meshes(RigSpec(), tmp_path / "again")
    assert again.funnel_path.read_bytes() == default_files.funnel_path.read_bytes()
    assert again.gate_path.read_bytes() == default_files.gate_path.read_bytes()
    assert again.funnel_sha256 == default_files.funnel_sha256
    # rewriting in place keeps the bytes
    third = write_rig_meshes(RigSpec(), tmp_path / "again")
    assert third == again


def test_deterministic_across_processes(default_files, tmp_path):
    code = (
        "import sys; from ricecal.model.rig import RigSpec, write_rig_meshes;"
        "m = write_rig_meshes(RigSpec(), sys.argv[1]); print(m.funnel_sha256, m.gate_sha256)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path)], check=True, capture_output=True, text=True
    ).stdout.split()
    assert out == [default_files.funnel_sha256, default_files.gate_sha256]


def test_different_rigs_coexist(default_files, tmp_path):
    a = write_rig_meshes(RigSpec(), tmp_path)
    b = write_rig_meshes(RigSpec(outlet_diameter_mm=14.0), tmp_path)
    assert a.funnel_path != b.funnel_path and a.gate_path != b.gate_path
    assert a.funnel_sha256 != b.funnel_sha256
    assert a.funnel_path.exists() and b.funnel_path.exists()
    # plate radius and material do not change the meshes, so not the names either
    c = write_rig_meshes(RigSpec(plate_radius_mm=150.0), tmp_path)
    assert c.funnel_path == a.funnel_path


def test_stl_is_liggghts_ascii(default_files):
    """Line grammar LIGGGHTS 3.8's input_mesh_tri.cpp needs for ASCII STL."""
    text = default_files.funnel_path.read_text()
    lines = text.splitlines()
    assert lines[0].split()[0] == "solid"  # otherwise LIGGGHTS reads it as binary
    assert lines[-1].split()[0] == "endsolid"
    assert str(default_files.funnel_path).endswith(".stl")  # LIGGGHTS checks the extension
    body = lines[1:-1]
    assert len(body) % 7 == 0
    for i in range(0, len(body), 7):
        facet = [ln.split() for ln in body[i : i + 7]]
        assert facet[0][:2] == ["facet", "normal"] and len(facet[0]) == 5
        assert facet[1] == ["outer", "loop"]
        assert all(f[0] == "vertex" and len(f) == 4 for f in facet[2:5])
        assert facet[5] == ["endloop"] and facet[6] == ["endfacet"]
    assert "nan" not in text.lower() and "inf" not in text.lower()
    assert not re.search(r"-0\.0(\s|$)", text, flags=re.M)  # no negative zeros
    assert not any(ln.endswith("&") for ln in lines)  # '&' would join lines in LIGGGHTS


def test_measure_missing_file(tmp_path):
    with pytest.raises(InputError):
        measure_stl(tmp_path / "nope.stl")


def test_measure_flags_bad_mesh(tmp_path):
    """A duplicated triangle and a flipped one are reported."""
    import meshio

    mesh = funnel_mesh(RigSpec(n_segments=12))
    tris = mesh.cells_dict["triangle"].copy()
    tris = np.concatenate([tris, tris[:1]])
    tris[5] = tris[5][::-1]
    bad = meshio.Mesh(mesh.points, [("triangle", tris)])
    path = tmp_path / "bad.stl"
    meshio.write(path, bad, file_format="stl", binary=False)
    m = measure_stl(path)
    assert not m["ok"]
    assert m["n_duplicate_triangles"] == 1
    assert m["max_triangles_per_edge"] > 2
    assert not m["consistently_oriented"]
