"""Funnel rig of the angle-of-repose test: parameters, STL meshes, and mesh checks.

The rig follows the paper's AOR test: a funnel whose straight tube is 50 mm long with
an outlet of 15 mm inner diameter, the outlet 50 mm above a stainless-steel plate. The
funnel is filled with the gate closed, then the gate opens and the grains discharge
onto the plate.

Coordinate frame (the whole project): the plate is the plane z = 0, the funnel axis is
x = y = 0, z points up. Meshes are written in **millimetres**; the deck loads them with
``scale 0.001``. The plate is not a mesh (the deck uses a ``zplane`` primitive wall).

Mesh conventions
----------------
* The tube and the cone are one welded triangle mesh, open at the top rim and at the
  outlet rim (exactly two boundary loops), every edge shared by at most two triangles.
* Every ring of the funnel is a regular ``n_segments``-gon whose **inscribed** radius
  (apothem, the distance from the axis to the flat facets) equals the nominal radius.
  Grains touch the flat facets, so the clear opening they see is the nominal diameter;
  the polygon's corners lie ``1/cos(pi/n) - 1`` (0.21 % for n = 48) further out.
* Normals (vertex winding, right-hand rule) of the funnel point **inward**, toward the
  axis, i.e. to the grain side (cone facets also tilt upward by the half-angle). Gate
  normals point **up** (+z), toward the grains resting on it. LIGGGHTS ignores the
  ``facet normal`` line of an STL and computes normals from the vertex order, so the
  winding is what counts; contacts with ``wall/gran`` are two-sided anyway.
* The tube and cone are subdivided along the axis so every quad is about twice as
  long as wide (smallest triangle angle about 20 degrees or more): far above the
  LIGGGHTS soft limit of 0.5 degrees, and it leaves room for a ``curvature`` setting
  above the 360/n degree kink between neighbouring facets.
* Coordinates are rounded to 1e-6 mm before writing so that the same parameters give
  the same file bytes.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import os
import tempfile
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import meshio
import numpy as np

from ricecal.errors import ConfigError, InputError
from ricecal.model.keys import note, note_section

logger = logging.getLogger(__name__)

#: Bumped whenever the mesh construction changes, so file names (hashes) change too.
MESH_FORMAT_VERSION = 1
#: Vertical gap between the tube bottom (outlet rim) and the gate's upper face, mm.
GATE_GAP_MM = 0.5
#: How far the gate disk reaches beyond the outlet's inscribed radius, mm.
GATE_OVERHANG_MM = 2.5
#: Target axial-to-circumferential side ratio of the funnel's quads.
_TARGET_ASPECT = 2.0
#: Decimal places of millimetres kept in the STL files (1e-6 mm = 1 nm).
_DECIMALS = 6
#: LIGGGHTS warns about triangles with an angle below this (degrees).
LIGGGHTS_MIN_ANGLE_SOFT_DEG = 0.5
#: Allowed plate materials (the paper's plate is stainless steel).
PLATE_MATERIALS = ("stainless_steel",)
#: Speed of ricecal's slide gate, m/s (``simulation.gate_opening_s`` sets another).
GATE_SPEED_M_S = 1.0

_MIN_SEGMENTS = 8
_MAX_SEGMENTS = 180
_MIN_HALF_ANGLE_DEG = 5.0
_MAX_HALF_ANGLE_DEG = 80.0
#: What the rig validator checks beyond > 0 (for the reference).
_RIG_NOTES = {"top_diameter_mm": "larger than outlet_diameter_mm",
              "plate_radius_mm": "larger than the funnel's top radius"}


@dataclass(frozen=True)
class RigSpec:
    """Geometry of the funnel rig, in mm and degrees (YAML section ``rig:``).

    Parameters
    ----------
    outlet_diameter_mm : float, default 15.0
        Inner diameter of the straight tube and of its outlet, mm (paper: 15 mm). The
        tube polygon's inscribed diameter (flat-to-flat) equals this value.
    tube_length_mm : float, default 50.0
        Length of the straight tube below the cone, mm (paper: 50 mm).
    outlet_height_mm : float, default 50.0
        Height of the tube bottom (outlet rim) above the plate, mm (paper: 50 mm).
    cone_half_angle_deg : float, default 30.0
        Half-angle of the cone, measured from the axis, degrees; 5 to 80.
    top_diameter_mm : float, default 80.0
        Inner diameter of the cone at its top rim, mm; larger than the outlet.
    plate_radius_mm : float, default 100.0
        Radius of the plate, mm. The plate is an infinite plane in the deck; the radius
        only sizes the simulation box, so it must exceed the funnel's top radius.
    n_segments : int, default 48
        Number of facets around the axis (8 to 180; triangle count grows as n^2).
    plate : str, default "stainless_steel"
        Plate material; only ``"stainless_steel"`` for now.

    Raises
    ------
    ricecal.errors.ConfigError
        If a value is of the wrong type or out of range; the key is ``rig.<field>``.
    """

    outlet_diameter_mm: float = 15.0
    tube_length_mm: float = 50.0
    outlet_height_mm: float = 50.0
    cone_half_angle_deg: float = 30.0
    top_diameter_mm: float = 80.0
    plate_radius_mm: float = 100.0
    n_segments: int = 48
    plate: str = "stainless_steel"

    def __post_init__(self) -> None:
        for name in (
            "outlet_diameter_mm",
            "tube_length_mm",
            "outlet_height_mm",
            "cone_half_angle_deg",
            "top_diameter_mm",
            "plate_radius_mm",
        ):
            value = _as_float(getattr(self, name), f"rig.{name}")
            if value <= 0.0:
                raise ConfigError(f"rig.{name}", f"must be > 0, got {value:g}")
            object.__setattr__(self, name, value)

        n = getattr(self, "n_segments")
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
            raise ConfigError("rig.n_segments", f"must be an integer, got {n!r}")
        n = int(n)
        if not _MIN_SEGMENTS <= n <= _MAX_SEGMENTS:
            raise ConfigError(
                "rig.n_segments", f"must be between {_MIN_SEGMENTS} and {_MAX_SEGMENTS}, got {n}"
            )
        object.__setattr__(self, "n_segments", n)

        if not _MIN_HALF_ANGLE_DEG <= self.cone_half_angle_deg <= _MAX_HALF_ANGLE_DEG:
            raise ConfigError(
                "rig.cone_half_angle_deg",
                f"must be between {_MIN_HALF_ANGLE_DEG:g} and {_MAX_HALF_ANGLE_DEG:g} degrees "
                f"(measured from the axis), got {self.cone_half_angle_deg:g}",
            )
        if self.top_diameter_mm <= self.outlet_diameter_mm:
            raise ConfigError(
                "rig.top_diameter_mm",
                f"must be larger than rig.outlet_diameter_mm ({self.outlet_diameter_mm:g} mm), "
                f"got {self.top_diameter_mm:g}",
            )
        top_corner_r = 0.5 * self.top_diameter_mm / math.cos(math.pi / n)
        if self.plate_radius_mm <= top_corner_r:
            raise ConfigError(
                "rig.plate_radius_mm",
                f"must exceed the funnel's top radius ({top_corner_r:.3f} mm) so the funnel "
                f"fits in the simulation box, got {self.plate_radius_mm:g}",
            )
        if self.plate not in PLATE_MATERIALS:
            raise ConfigError(
                "rig.plate",
                f"unknown plate material {self.plate!r}; allowed: {', '.join(PLATE_MATERIALS)}",
            )

    # ---- construction from YAML -------------------------------------------------------

    @classmethod
    def from_mapping(cls, d: Mapping[str, Any] | None, source: str | None = None) -> "RigSpec":
        """Build a rig from the YAML ``rig:`` mapping; missing keys take the defaults.

        Parameters
        ----------
        d : mapping or None
            Keys are the field names of :class:`RigSpec` (``outlet_diameter_mm``, ...,
            ``plate``). ``None`` (an empty ``rig:`` section) gives the default rig.
        source : str, optional
            File name to put in error messages.

        Returns
        -------
        RigSpec

        Raises
        ------
        ricecal.errors.ConfigError
            On an unknown key (named ``rig.<key>``), a non-mapping, or an invalid value.
        """
        if d is None:
            d = {}
        if not isinstance(d, Mapping):
            raise ConfigError("rig", f"must be a mapping of rig settings, got {type(d).__name__}", source)
        known = [f.name for f in fields(cls)]
        note_section("rig.", known)
        for f in fields(cls):
            if f.name == "n_segments":
                note("rig.n_segments", "integer", default=f.default, lo=_MIN_SEGMENTS, hi=_MAX_SEGMENTS)
            elif f.name == "plate":
                note("rig.plate", "choice", default=f.default, choices=PLATE_MATERIALS)
            elif f.name == "cone_half_angle_deg":
                note("rig.cone_half_angle_deg", "number", default=f.default, lo=_MIN_HALF_ANGLE_DEG,
                     hi=_MAX_HALF_ANGLE_DEG)
            else:
                note(f"rig.{f.name}", "number", default=f.default, lo=0.0, open_lo=True, note=_RIG_NOTES.get(f.name, ""))
        for key in d:
            if key not in known:
                raise ConfigError(f"rig.{key}", f"unknown key; known keys: {', '.join(known)}", source)
        try:
            return cls(**dict(d))
        except ConfigError as err:
            if source is None:
                raise
            raise ConfigError(err.key, err.problem, source) from None

    def as_dict(self) -> dict[str, Any]:
        """Return the fields as a plain dict (the YAML ``rig:`` form)."""
        return asdict(self)

    # ---- derived quantities -------------------------------------------------------------

    @property
    def outlet_z_mm(self) -> float:
        """Height of the outlet rim (tube bottom) above the plate, mm."""
        return self.outlet_height_mm

    @property
    def tube_top_z_mm(self) -> float:
        """Height of the tube/cone junction above the plate, mm."""
        return self.outlet_height_mm + self.tube_length_mm

    @property
    def cone_height_mm(self) -> float:
        """Vertical height of the cone (tube top to top rim), mm."""
        dr = 0.5 * (self.top_diameter_mm - self.outlet_diameter_mm)
        return dr / math.tan(math.radians(self.cone_half_angle_deg))

    @property
    def funnel_top_z_mm(self) -> float:
        """Height of the funnel's top rim above the plate, mm."""
        return self.tube_top_z_mm + self.cone_height_mm

    @property
    def funnel_volume_mm3(self) -> float:
        """Capacity of tube plus cone frustum, mm^3, for circular sections of the nominal
        diameters (the n-gon holds ``n tan(pi/n) / pi`` times this, +0.14 % for n = 48)."""
        r = 0.5 * self.outlet_diameter_mm
        big = 0.5 * self.top_diameter_mm
        tube = math.pi * r * r * self.tube_length_mm
        frustum = math.pi * self.cone_height_mm / 3.0 * (r * r + r * big + big * big)
        return tube + frustum

    @property
    def gate_z_mm(self) -> float:
        """Height of the gate's upper face: ``GATE_GAP_MM`` below the outlet rim, mm."""
        return self.outlet_height_mm - GATE_GAP_MM

    @property
    def gate_opening_travel_mm(self) -> float:
        """How far the slide gate moves from closed until the outlet is fully uncovered, mm."""
        return 0.5 * (self.gate_diameter_mm + self.outlet_diameter_mm)

    def gate_speed_m_s(self, opening_s: float | None = None) -> float:
        """Slide speed that opens the outlet in ``opening_s`` (None: :data:`GATE_SPEED_M_S`), m/s."""
        return GATE_SPEED_M_S if opening_s is None else self.gate_opening_travel_mm * 1e-3 / float(opening_s)

    def default_gate_opening_s(self) -> float:
        """Time ricecal's own gate takes to uncover the outlet, s."""
        return self.gate_opening_travel_mm * 1e-3 / GATE_SPEED_M_S

    @property
    def gate_diameter_mm(self) -> float:
        """Inscribed diameter of the gate disk (outlet plus ``GATE_OVERHANG_MM`` each side), mm."""
        return self.outlet_diameter_mm + 2.0 * GATE_OVERHANG_MM

    @property
    def mesh_hash(self) -> str:
        """12 hex digits identifying the meshes of this rig (file names use it).

        Hashes the fields that shape the meshes (not ``plate_radius_mm`` nor ``plate``),
        the gate constants and ``MESH_FORMAT_VERSION``.
        """
        key = {
            "version": MESH_FORMAT_VERSION,
            "outlet_diameter_mm": self.outlet_diameter_mm,
            "tube_length_mm": self.tube_length_mm,
            "outlet_height_mm": self.outlet_height_mm,
            "cone_half_angle_deg": self.cone_half_angle_deg,
            "top_diameter_mm": self.top_diameter_mm,
            "n_segments": self.n_segments,
            "gate_gap_mm": GATE_GAP_MM,
            "gate_overhang_mm": GATE_OVERHANG_MM,
        }
        text = json.dumps(key, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode("ascii")).hexdigest()[:12]


def _as_float(value: Any, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ConfigError(key, f"must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ConfigError(key, f"must be finite, got {value!r}")
    return value


# ---- mesh construction ---------------------------------------------------------------------


def _ring(apothem_mm: float, z_mm: float, n: int) -> np.ndarray:
    """Vertices of a regular n-gon with the given inscribed radius at height z, (n, 3)."""
    theta = 2.0 * np.pi * np.arange(n) / n
    rc = apothem_mm / math.cos(math.pi / n)
    return np.column_stack([rc * np.cos(theta), rc * np.sin(theta), np.full(n, z_mm)])


def _quantize(a: np.ndarray) -> np.ndarray:
    """Round to ``_DECIMALS`` places and turn -0.0 into 0.0 (byte-stable output)."""
    out = np.round(np.asarray(a, dtype=float), _DECIMALS)
    out[out == 0.0] = 0.0
    return out


def _unit_normals(points: np.ndarray, tris: np.ndarray) -> np.ndarray:
    p = points[tris]
    nrm = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    nrm /= np.linalg.norm(nrm, axis=1)[:, None]
    return _quantize(nrm)


def _make_mesh(points: np.ndarray, tris: np.ndarray) -> meshio.Mesh:
    points = _quantize(points)
    tris = np.asarray(tris, dtype=np.int64)
    return meshio.Mesh(
        points, [("triangle", tris)], cell_data={"facet_normals": [_unit_normals(points, tris)]}
    )


def _funnel_rings(rig: RigSpec) -> tuple[np.ndarray, np.ndarray]:
    """Inscribed radii and heights of the funnel's rings, outlet rim first, mm."""
    n = rig.n_segments
    t = math.tan(math.pi / n)
    r0 = 0.5 * rig.outlet_diameter_mm
    big = 0.5 * rig.top_diameter_mm
    # tube: uniform rings, axial step ~ _TARGET_ASPECT x facet width
    width = 2.0 * r0 * t
    m_tube = max(1, round(rig.tube_length_mm / (_TARGET_ASPECT * width)))
    z_tube = rig.outlet_z_mm + rig.tube_length_mm * np.arange(m_tube + 1) / m_tube
    r_tube = np.full(m_tube + 1, r0)
    # cone: geometric rings, slant step ~ _TARGET_ASPECT x local facet width
    sin_a = math.sin(math.radians(rig.cone_half_angle_deg))
    q_target = 1.0 + _TARGET_ASPECT * 2.0 * t * sin_a
    m_cone = max(1, round(math.log(big / r0) / math.log(q_target)))
    r_cone = r0 * (big / r0) ** (np.arange(1, m_cone + 1) / m_cone)
    r_cone[-1] = big
    z_cone = rig.tube_top_z_mm + (r_cone - r0) / math.tan(math.radians(rig.cone_half_angle_deg))
    z_cone[-1] = rig.funnel_top_z_mm
    return np.concatenate([r_tube, r_cone]), np.concatenate([z_tube, z_cone])


def funnel_mesh(rig: RigSpec) -> meshio.Mesh:
    """Triangle mesh of the funnel's inner surface (tube and cone), mm.

    One welded, edge-manifold surface open at the top rim and at the outlet rim. Rings
    are regular ``rig.n_segments``-gons whose inscribed radius is the nominal radius.
    Normals (vertex winding) point inward, toward the axis (the grain side).

    Parameters
    ----------
    rig : RigSpec

    Returns
    -------
    meshio.Mesh
        Points in mm, one ``triangle`` cell block, cell data ``facet_normals``.
    """
    n = rig.n_segments
    radii, zs = _funnel_rings(rig)
    points = np.concatenate([_ring(r, z, n) for r, z in zip(radii, zs)])
    j = np.arange(n)
    jn = (j + 1) % n
    tris = []
    for k in range(len(radii) - 1):
        lo, hi = k * n, (k + 1) * n
        # winding (lower j, upper j, lower j+1) gives a normal toward the axis
        tris.append(np.column_stack([lo + j, hi + j, lo + jn]))
        tris.append(np.column_stack([lo + jn, hi + j, hi + jn]))
    mesh = _make_mesh(points, np.concatenate(tris))
    logger.debug(
        "funnel mesh: %d rings (%d tube), %d triangles",
        len(radii),
        int(np.sum(radii == radii[0])) - 1,
        len(mesh.cells[0].data),
    )
    return mesh


def gate_mesh(rig: RigSpec) -> meshio.Mesh:
    """Flat disk that closes the outlet during the fill, mm.

    A triangle fan (``rig.n_segments`` triangles) in the plane
    ``z = rig.gate_z_mm`` (``GATE_GAP_MM`` = 0.5 mm below the outlet rim), with inscribed
    diameter ``rig.gate_diameter_mm`` (``GATE_OVERHANG_MM`` = 2.5 mm beyond the outlet
    all round). Normals point up (+z), toward the grains. The deck moves it away to open.

    Parameters
    ----------
    rig : RigSpec

    Returns
    -------
    meshio.Mesh
    """
    n = rig.n_segments
    points = np.concatenate([[[0.0, 0.0, rig.gate_z_mm]], _ring(0.5 * rig.gate_diameter_mm, rig.gate_z_mm, n)])
    j = np.arange(n)
    tris = np.column_stack([np.zeros(n, dtype=np.int64), 1 + j, 1 + (j + 1) % n])
    return _make_mesh(points, tris)


# ---- writing ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class RigMeshes:
    """STL files of one rig, as written by :func:`write_rig_meshes`.

    Parameters
    ----------
    funnel_path, gate_path : pathlib.Path
        ``<directory>/funnel-<hash>.stl`` and ``<directory>/gate-<hash>.stl``, with
        ``<hash>`` = :attr:`RigSpec.mesh_hash`; relative if the directory was.
    funnel_sha256, gate_sha256 : str
        SHA-256 (hex) of the file bytes.
    """

    funnel_path: Path
    gate_path: Path
    funnel_sha256: str
    gate_sha256: str


def _write_stl(mesh: meshio.Mesh, path: Path) -> str:
    """Write ASCII STL through meshio, atomically; return the SHA-256 of the bytes."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        os.chmod(tmp, 0o644)  # mkstemp creates 0600; meshes are ordinary shared files
        meshio.write(tmp, mesh, file_format="stl", binary=False)
        data = Path(tmp).read_bytes()
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return hashlib.sha256(data).hexdigest()


def write_rig_meshes(rig: RigSpec, directory: str | os.PathLike) -> RigMeshes:
    """Write the funnel and gate meshes of ``rig`` as ASCII STL (mm) into ``directory``.

    Same parameters give byte-identical files with the same names; rigs with different
    mesh parameters get different names, so they can share one directory. The files
    are written to a temporary name and renamed into place.

    Parameters
    ----------
    rig : RigSpec
    directory : str or os.PathLike
        Created if missing.

    Returns
    -------
    RigMeshes
    """
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    h = rig.mesh_hash
    funnel_path = out / f"funnel-{h}.stl"
    gate_path = out / f"gate-{h}.stl"
    funnel_sha = _write_stl(funnel_mesh(rig), funnel_path)
    gate_sha = _write_stl(gate_mesh(rig), gate_path)
    logger.info("wrote rig meshes %s and %s", funnel_path, gate_path)
    return RigMeshes(funnel_path, gate_path, funnel_sha, gate_sha)


# ---- measuring ---------------------------------------------------------------------------------


def _boundary_loops(boundary_edges: np.ndarray) -> list[list[int]] | None:
    """Chain boundary edges into closed vertex loops; None if they do not form simple loops."""
    nbrs: dict[int, list[int]] = {}
    for a, b in boundary_edges:
        nbrs.setdefault(int(a), []).append(int(b))
        nbrs.setdefault(int(b), []).append(int(a))
    if any(len(v) != 2 for v in nbrs.values()):
        return None
    loops, seen = [], set()
    for start in sorted(nbrs):
        if start in seen:
            continue
        loop, prev, cur = [start], None, start
        seen.add(start)
        while True:
            a, b = nbrs[cur]
            nxt = b if a == prev else a
            if nxt == start:
                break
            loop.append(nxt)
            seen.add(nxt)
            prev, cur = cur, nxt
        loops.append(loop)
    return loops


def _n_components(n_points: int, tris: np.ndarray) -> int:
    parent = list(range(n_points))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for a, b, c in tris:
        ra, rb, rc = find(int(a)), find(int(b)), find(int(c))
        parent[rb] = ra
        parent[find(rc)] = ra
    used = np.unique(tris)
    return len({find(int(i)) for i in used})


def measure_stl(path: str | os.PathLike) -> dict[str, Any]:
    """Read an STL (meshio) and measure the rig geometry and the mesh quality.

    Radii are measured about the project axis x = y = 0. A ring's *inscribed* diameter
    is twice the mean distance of its edge midpoints from the axis (flat-to-flat), its
    *circumscribed* diameter twice the mean vertex distance.

    Parameters
    ----------
    path : str or os.PathLike
        STL file in mm.

    Returns
    -------
    dict
        Always: ``path``, ``kind`` (``"funnel"`` if any facet is not horizontal, else
        ``"gate"``), ``n_vertices``, ``n_triangles``, ``n_components``,
        ``max_triangles_per_edge``, ``n_boundary_loops``, ``boundary_loops`` (list of
        dicts ``z_mm``, ``inscribed_diameter_mm``, ``circumscribed_diameter_mm``,
        ``n_edges``, lowest first), ``n_zero_area_triangles``, ``n_duplicate_triangles``,
        ``min_angle_deg``, ``consistently_oriented``, ``normal_orientation``
        (``"inward"``, ``"outward"``, ``"up"``, ``"down"`` or ``"mixed"``),
        ``problems`` (list of str) and ``ok`` (no problems).
        Funnel: ``outlet_diameter_mm`` and ``top_diameter_mm`` (inscribed),
        ``outlet_height_mm``, ``tube_length_mm``, ``cone_height_mm``,
        ``funnel_top_z_mm``, ``cone_half_angle_deg`` and its ``..._spread_deg``
        (max - min over the cone facets). Gate: ``z_mm``, ``diameter_mm`` (inscribed),
        ``circumscribed_diameter_mm``.

    Raises
    ------
    ricecal.errors.InputError
        If the file is missing, unreadable or holds no triangles.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: mesh file not found")
    try:
        # meshio first tries the file as binary STL; on ASCII files the bogus triangle
        # count from the "solid" header overflows a numpy scalar: harmless, silenced
        with np.errstate(over="ignore"):
            mesh = meshio.read(path, file_format="stl")
    except Exception as exc:  # meshio raises assorted errors on bad files
        raise InputError(f"{path}: cannot read STL ({exc})") from exc
    if "triangle" not in mesh.cells_dict or len(mesh.cells_dict["triangle"]) == 0:
        raise InputError(f"{path}: STL holds no triangles")
    pts = np.asarray(mesh.points, dtype=float)
    tris = np.asarray(mesh.cells_dict["triangle"], dtype=np.int64)
    problems: list[str] = []
    res: dict[str, Any] = {"path": str(path), "n_vertices": int(len(pts)), "n_triangles": int(len(tris))}

    # triangle shape
    p = pts[tris]
    cross = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    area2 = np.linalg.norm(cross, axis=1)
    zero = area2 <= 1e-12 * max(1.0, float(np.ptp(pts, axis=0).max()) ** 2)
    res["n_zero_area_triangles"] = int(np.sum(zero))
    angles = []
    for i in range(3):
        u = p[:, (i + 1) % 3] - p[:, i]
        v = p[:, (i + 2) % 3] - p[:, i]
        cosang = np.einsum("ij,ij->i", u, v) / np.maximum(
            np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1), 1e-300
        )
        angles.append(np.degrees(np.arccos(np.clip(cosang, -1.0, 1.0))))
    res["min_angle_deg"] = float(np.min(angles))
    normals = cross / np.maximum(area2, 1e-300)[:, None]

    # topology
    res["n_duplicate_triangles"] = int(len(tris) - len(np.unique(np.sort(tris, axis=1), axis=0)))
    directed = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    undirected = np.sort(directed, axis=1)
    edges, counts = np.unique(undirected, axis=0, return_counts=True)
    res["max_triangles_per_edge"] = int(counts.max())
    res["consistently_oriented"] = bool(len(np.unique(directed, axis=0)) == len(directed))
    res["n_components"] = _n_components(len(pts), tris)
    loops = _boundary_loops(edges[counts == 1])
    loop_info = []
    if loops is None:
        problems.append("boundary edges do not form simple closed loops")
    else:
        for loop in loops:
            lp = pts[loop]
            mid = 0.5 * (lp + np.roll(lp, -1, axis=0))
            loop_info.append(
                {
                    "z_mm": float(lp[:, 2].mean()),
                    "inscribed_diameter_mm": float(2.0 * np.hypot(mid[:, 0], mid[:, 1]).mean()),
                    "circumscribed_diameter_mm": float(2.0 * np.hypot(lp[:, 0], lp[:, 1]).mean()),
                    "n_edges": len(loop),
                }
            )
        loop_info.sort(key=lambda d: d["z_mm"])
    res["n_boundary_loops"] = len(loop_info)
    res["boundary_loops"] = loop_info

    # orientation and kind
    horizontal = np.abs(normals[:, 2]) > 1.0 - 1e-9
    res["kind"] = "gate" if bool(np.all(horizontal)) else "funnel"
    centroid = p.mean(axis=1)
    if res["kind"] == "gate":
        up = normals[:, 2] > 0
        res["normal_orientation"] = "up" if up.all() else "down" if (~up).all() else "mixed"
    else:
        radial = normals[:, 0] * centroid[:, 0] + normals[:, 1] * centroid[:, 1]
        inward = radial < 0
        res["normal_orientation"] = "inward" if inward.all() else "outward" if (~inward).all() else "mixed"

    if res["kind"] == "funnel" and len(loop_info) == 2:
        outlet, top = loop_info
        vertical = np.abs(normals[:, 2]) < 1e-3
        tube_top = float(p[vertical][:, :, 2].max()) if vertical.any() else outlet["z_mm"]
        cone = ~vertical
        half = np.degrees(np.arcsin(np.clip(np.abs(normals[cone, 2]), 0.0, 1.0)))
        res.update(
            outlet_diameter_mm=outlet["inscribed_diameter_mm"],
            outlet_height_mm=outlet["z_mm"],
            tube_length_mm=tube_top - outlet["z_mm"],
            top_diameter_mm=top["inscribed_diameter_mm"],
            funnel_top_z_mm=top["z_mm"],
            cone_height_mm=top["z_mm"] - tube_top,
            cone_half_angle_deg=float(np.average(half, weights=area2[cone])) if cone.any() else float("nan"),
            cone_half_angle_spread_deg=float(np.ptp(half)) if cone.any() else float("nan"),
        )
    elif res["kind"] == "gate" and len(loop_info) == 1:
        res.update(
            z_mm=float(pts[:, 2].mean()),
            diameter_mm=loop_info[0]["inscribed_diameter_mm"],
            circumscribed_diameter_mm=loop_info[0]["circumscribed_diameter_mm"],
        )

    expected_loops = 2 if res["kind"] == "funnel" else 1
    if res["n_boundary_loops"] != expected_loops:
        problems.append(f"{res['n_boundary_loops']} boundary loops, expected {expected_loops} for a {res['kind']}")
    if res["max_triangles_per_edge"] > 2:
        problems.append(f"an edge is shared by {res['max_triangles_per_edge']} triangles (max 2)")
    if res["n_zero_area_triangles"]:
        problems.append(f"{res['n_zero_area_triangles']} zero-area triangles")
    if res["n_duplicate_triangles"]:
        problems.append(f"{res['n_duplicate_triangles']} duplicate triangles")
    if not res["consistently_oriented"]:
        problems.append("triangle orientation is not consistent")
    if res["normal_orientation"] == "mixed":
        problems.append("normals point both ways")
    if res["n_components"] != 1:
        problems.append(f"{res['n_components']} disconnected pieces")
    if res["min_angle_deg"] < LIGGGHTS_MIN_ANGLE_SOFT_DEG:
        problems.append(
            f"smallest triangle angle {res['min_angle_deg']:.3g} deg is below the LIGGGHTS soft limit "
            f"{LIGGGHTS_MIN_ANGLE_SOFT_DEG} deg"
        )
    res["problems"] = problems
    res["ok"] = not problems
    return res
