"""Readers for LIGGGHTS particle output: ``dump custom`` text and ``dump custom/vtk`` VTU.

All readers return a :class:`ricecal.model.particles.Particles` in SI units (m, m/s), with
the spheres sorted by atom id when the id is written.

Text dumps (``dump custom``)
    One or more snapshots, each ``ITEM: TIMESTEP`` / ``ITEM: NUMBER OF ATOMS`` /
    ``ITEM: BOX BOUNDS ...`` / ``ITEM: ATOMS <columns>`` followed by one line per atom.
    Columns are found by name in the ``ITEM: ATOMS`` header, in any order; unknown
    columns are ignored. Positions come from ``x y z`` (or ``xu yu zu``), else from
    scaled ``xs ys zs`` (or ``xsu ysu zsu``) with the orthogonal box bounds. The radius
    comes from ``radius`` (else ``diameter`` / 2). Optional: ``id``, ``type``, ``mol``,
    ``vx vy vz``. The LAST complete snapshot is returned; an incomplete last snapshot
    (file cut while LIGGGHTS was writing it) is skipped with a warning. Files ending in
    ``.gz`` are decompressed.

VTU (``dump custom/vtk ... file.vtu``)
    Read with meshio. LIGGGHTS 3.8 writes the positions as the VTK ``Points`` (Float32)
    and point-data arrays named ``id``, ``type``, ``mol`` (only with a molecular atom
    style), ``radius``, ``v`` (3 components) and ``omega`` (3 components); the timestep
    is not stored in the file, so it is taken from trailing digits of the file name
    (``rice12000.vtu`` -> 12000) when there are any. Array names are matched
    case-insensitively against a few aliases (see ``_VTU_ALIASES``).
"""

from __future__ import annotations

import gzip
import logging
import mmap
import re
from pathlib import Path

import numpy as np

from ricecal.errors import InputError, ResultError
from ricecal.model.particles import Particles

log = logging.getLogger(__name__)

#: Suffixes read as LIGGGHTS/LAMMPS ``dump custom`` text.
TEXT_SUFFIXES = frozenset({".dump", ".liggghts", ".lammpstrj", ".atom", ".txt", ".gz"})
#: Suffixes read with meshio as VTK output of ``dump custom/vtk``.
VTK_SUFFIXES = frozenset({".vtu", ".vtk"})

_RADIUS_HINT = (
    "add `radius` to the dump command, e.g. "
    "`dump d1 all custom 1000 post/dump*.liggghts id type mol x y z radius vx vy vz`"
)

_VTU_ALIASES = {
    "id": ("id", "ids", "atom_id", "atomid"),
    "type": ("type", "types", "atom_type", "atomtype"),
    "mol": ("mol", "molecule", "mol_id", "molid", "id_multisphere", "clump", "body"),
    "radius": ("radius", "radii", "rad", "r"),
    "diameter": ("diameter", "diam", "d"),
    "v": ("v", "vel", "velocity", "velocities"),
}


class _BadSnapshot(Exception):
    """Internal: the snapshot being parsed is incomplete or corrupt."""


def _check_file(path: str | Path, what: str) -> Path:
    p = Path(path)
    if not p.exists():
        raise ResultError(f"{p}: {what} not found; check the run's output directory "
                          "or rerun the simulation")
    if p.is_dir():
        raise ResultError(f"{p}: is a directory, expected a {what} file")
    if p.stat().st_size == 0:
        raise ResultError(f"{p}: {what} is empty (0 bytes); the run probably stopped "
                          "before writing it -- check log.liggghts and rerun")
    return p


# --------------------------------------------------------------------------- text dump

def _parse_snapshot(block: bytes, path: Path) -> tuple[int, int, list, list[str], np.ndarray]:
    """Parse one ``dump custom`` snapshot; raise ``_BadSnapshot`` if incomplete/corrupt.

    Returns timestep, number of atoms, box bounds (3 rows of floats), column names and
    the (n, ncol) float table.
    """
    lines = block.split(b"\n")
    # After the split the last element is b"" when the block ends with a newline, or a
    # line cut short by truncation otherwise; both are dropped.
    unterminated = not block.endswith(b"\n")
    lines = lines[:-1]
    timestep = n = None
    bounds: list = []
    cols: list[str] | None = None
    table = None
    i = 0
    try:
        while i < len(lines):
            line = lines[i].strip()
            if not line:
                i += 1
                continue
            if not line.startswith(b"ITEM:"):
                raise _BadSnapshot(f"unexpected line {line[:40]!r} (more atom lines "
                                   "than announced, or a corrupt file)")
            item = line[5:].strip()
            if item == b"TIMESTEP":
                timestep = int(lines[i + 1])
                i += 2
            elif item.startswith(b"NUMBER OF ATOMS"):
                n = int(lines[i + 1])
                i += 2
            elif item.startswith(b"BOX BOUNDS"):
                if i + 3 >= len(lines):
                    raise IndexError
                bounds = [[float(t) for t in lines[i + k].split()] for k in (1, 2, 3)]
                i += 4
            elif item.startswith(b"ATOMS"):
                if n is None:
                    raise _BadSnapshot("ITEM: ATOMS before ITEM: NUMBER OF ATOMS")
                cols = [c.decode("ascii", "replace").lower() for c in item.split()[1:]]
                rows = lines[i + 1:i + 1 + n]
                if len(rows) < n:
                    cut = " (last line not terminated)" if unterminated else ""
                    raise _BadSnapshot(f"only {len(rows)} of {n} atom lines{cut}")
                tokens = b" ".join(rows).split()
                if len(tokens) != n * len(cols):
                    raise _BadSnapshot(f"{len(tokens)} values in the atom lines, expected "
                                       f"{n} x {len(cols)} columns")
                table = np.array(tokens, dtype=float).reshape(n, len(cols))
                i += 1 + n
            else:  # ITEM: TIME, ITEM: UNITS, ... -> skip its value lines
                i += 1
                while i < len(lines) and not lines[i].startswith(b"ITEM:"):
                    i += 1
    except IndexError:
        raise _BadSnapshot("header cut short") from None
    except ValueError as exc:
        raise _BadSnapshot(f"non-numeric value ({exc})") from None
    if timestep is None or n is None:
        raise _BadSnapshot("missing ITEM: TIMESTEP or ITEM: NUMBER OF ATOMS")
    if cols is None or table is None:
        raise _BadSnapshot("header only, no ITEM: ATOMS section")
    if len(bounds) != 3:
        raise _BadSnapshot("missing ITEM: BOX BOUNDS")
    return timestep, n, bounds, cols, table


def _particles_from_table(path: Path, timestep: int, bounds: list, cols: list[str],
                          table: np.ndarray) -> Particles:
    idx = {c: k for k, c in enumerate(cols)}

    def col(name: str) -> np.ndarray | None:
        return table[:, idx[name]] if name in idx else None

    for names, scaled in ((("x", "y", "z"), False), (("xu", "yu", "zu"), False),
                          (("xs", "ys", "zs"), True), (("xsu", "ysu", "zsu"), True)):
        if all(c in idx for c in names):
            pos = np.column_stack([col(c) for c in names])
            if scaled:
                if any(len(b) != 2 for b in bounds):
                    raise ResultError(f"{path}: scaled coordinates {' '.join(names)} in a "
                                      "triclinic box are not supported; dump `x y z`")
                lo = np.array([b[0] for b in bounds])
                hi = np.array([b[1] for b in bounds])
                pos = lo + pos * (hi - lo)
            break
    else:
        raise ResultError(f"{path}: no position columns (x y z or xs ys zs) in "
                          f"ITEM: ATOMS {' '.join(cols)}; {_RADIUS_HINT}")
    if "radius" in idx:
        radii = col("radius")
    elif "diameter" in idx:
        radii = 0.5 * col("diameter")
    else:
        raise ResultError(f"{path}: no `radius` column in ITEM: ATOMS {' '.join(cols)}; "
                          f"{_RADIUS_HINT}")

    def as_int(name: str) -> np.ndarray | None:
        c = col(name)
        return None if c is None else np.rint(c).astype(np.int64)

    ids, atype, mol = as_int("id"), as_int("type"), as_int("mol")
    vel = (np.column_stack([col("vx"), col("vy"), col("vz")])
           if all(c in idx for c in ("vx", "vy", "vz")) else None)
    order = np.argsort(ids, kind="stable") if ids is not None else slice(None)
    take = (lambda a: None if a is None else a[order])  # noqa: E731
    meta = {"path": str(path), "format": "dump", "columns": tuple(cols),
            "box_bounds_m": tuple(tuple(b) for b in bounds), "ids": take(ids)}
    return Particles(positions_m=pos[order], radii_m=radii[order], mol=take(mol),
                     atom_type=take(atype), velocities_m_s=take(vel),
                     timestep=int(timestep), meta=meta)


def read_dump(path: str | Path) -> Particles:
    """Read the last complete snapshot of a LIGGGHTS ``dump custom`` text file.

    Parameters
    ----------
    path : str or pathlib.Path
        Dump file (optionally gzip-compressed, ``.gz``).

    Returns
    -------
    Particles
        Positions in m, radii in m, velocities in m/s; sorted by ``id`` if dumped.
        ``meta`` holds ``path``, ``format='dump'``, ``columns``, ``box_bounds_m``,
        ``ids`` and ``skipped_incomplete`` (number of trailing snapshots skipped).

    Raises
    ------
    ResultError
        Missing or empty file, no complete snapshot (truncated or header only), no
        position or ``radius`` column.
    """
    p = _check_file(path, "dump file")
    if p.suffix == ".gz":
        try:
            with gzip.open(p, "rb") as fh:
                data = fh.read()
        except (OSError, EOFError) as exc:
            raise ResultError(f"{p}: cannot decompress ({exc}); the file is corrupt or "
                              "truncated -- rerun or use an earlier dump") from None
        return _read_dump_bytes(p, data)
    with open(p, "rb") as fh, mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as mm:
        return _read_dump_bytes(p, mm)


def _read_dump_bytes(p: Path, data) -> Particles:
    marker = b"ITEM: TIMESTEP"
    end = len(data)
    skipped = 0
    first_problem = None
    while True:
        start = data.rfind(marker, 0, end)
        if start < 0:
            break
        try:
            parsed = _parse_snapshot(bytes(data[start:end]), p)
        except _BadSnapshot as exc:
            skipped += 1
            if first_problem is None:
                first_problem = str(exc)
            end = start
            continue
        if skipped:
            log.warning("%s: skipped %d incomplete snapshot(s) at the end of the file "
                        "(%s); using timestep %d", p, skipped, first_problem, parsed[0])
        particles = _particles_from_table(p, parsed[0], parsed[2], parsed[3], parsed[4])
        particles.meta["skipped_incomplete"] = skipped
        return particles
    if first_problem is None:
        raise ResultError(f"{p}: no 'ITEM: TIMESTEP' found; this is not a LIGGGHTS "
                          "`dump custom` text file")
    raise ResultError(f"{p}: no complete snapshot in the dump ({first_problem}); the run "
                      "was probably stopped while writing -- rerun it or dump more often")


# --------------------------------------------------------------------------------- VTU

def _find_array(point_data: dict, key: str):
    lowered = {name.strip().lower(): name for name in point_data}
    for alias in _VTU_ALIASES[key]:
        if alias in lowered:
            return np.asarray(point_data[lowered[alias]])
    return None


def read_vtu(path: str | Path, file_format: str | None = None) -> Particles:
    """Read a VTK file written by LIGGGHTS ``dump custom/vtk`` (``.vtu`` or legacy ``.vtk``).

    Parameters
    ----------
    path : str or pathlib.Path
        VTU file, e.g. ``post/rice12000.vtu``.
    file_format : {'vtu', 'vtk'}, optional
        meshio format; default from the suffix (``.vtk`` -> legacy VTK, else VTU).

    Returns
    -------
    Particles
        Positions (VTK points) in m, radii in m, velocities (array ``v``) in m/s; sorted
        by ``id`` if present. ``timestep`` comes from trailing digits of the file name
        (0 if none). ``meta`` holds ``path``, ``format='vtu'``, ``arrays`` and ``ids``.

    Raises
    ------
    ResultError
        Missing, empty or unreadable file, or no radius array.
    """
    import meshio  # local import: only needed for VTK output

    p = _check_file(path, "VTK file")
    if file_format is None:
        file_format = "vtk" if p.suffix.lower() == ".vtk" else "vtu"
    try:
        mesh = meshio.read(p, file_format=file_format)
    except (Exception, SystemExit) as exc:  # meshio raises many types, even SystemExit
        raise ResultError(f"{p}: cannot read as VTK ({type(exc).__name__}: {exc}); the "
                          "file is corrupt or truncated -- rerun or use an earlier dump"
                          ) from None
    pd = {k: np.asarray(v) for k, v in mesh.point_data.items()}
    n = mesh.points.shape[0]
    pos = np.zeros((n, 3))
    pos[:, :mesh.points.shape[1]] = mesh.points
    flat = {k: (v.reshape(n) if v.size == n else v) for k, v in pd.items()}
    radii = _find_array(flat, "radius")
    if radii is None:
        diam = _find_array(flat, "diameter")
        if diam is None:
            raise ResultError(f"{p}: no radius array among point data "
                              f"{sorted(pd)}; {_RADIUS_HINT.replace('custom', 'custom/vtk')}")
        radii = 0.5 * diam
    vel = _find_array(flat, "v")
    if vel is None and all(k in {c.lower() for c in flat} for k in ("vx", "vy", "vz")):
        low = {c.lower(): c for c in flat}
        vel = np.column_stack([flat[low[k]] for k in ("vx", "vy", "vz")])
    if vel is not None and vel.shape != (n, 3):
        vel = None

    def as_int(key: str) -> np.ndarray | None:
        a = _find_array(flat, key)
        return None if a is None or a.shape != (n,) else np.rint(a).astype(np.int64)

    ids, atype, mol = as_int("id"), as_int("type"), as_int("mol")
    timestep = 0
    for key in ("TIMESTEP", "timestep", "Timestep"):
        if key in mesh.field_data:
            timestep = int(np.ravel(mesh.field_data[key])[0])
            break
    else:
        m = re.search(r"(\d+)$", p.stem)
        if m:
            timestep = int(m.group(1))
    order = np.argsort(ids, kind="stable") if ids is not None else slice(None)
    take = (lambda a: None if a is None else a[order])  # noqa: E731
    meta = {"path": str(p), "format": "vtu", "arrays": tuple(pd), "ids": take(ids)}
    return Particles(positions_m=pos[order], radii_m=np.asarray(radii, float)[order],
                     mol=take(mol), atom_type=take(atype), velocities_m_s=take(vel),
                     timestep=timestep, meta=meta)


def read_particles(path: str | Path) -> Particles:
    """Read a particle snapshot, choosing the reader from the file suffix.

    ``.vtu`` / ``.vtk`` -> :func:`read_vtu`; ``.dump``, ``.liggghts``, ``.lammpstrj``,
    ``.atom``, ``.txt``, ``.gz`` or a numeric suffix (``dump.12000``) ->
    :func:`read_dump`; any other suffix is sniffed from the first bytes.

    Raises
    ------
    InputError
        The format cannot be recognised.
    ResultError
        As the readers (missing, empty, truncated file).
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix in VTK_SUFFIXES:
        return read_vtu(p)
    if suffix in TEXT_SUFFIXES or suffix[1:].isdigit():
        return read_dump(p)
    _check_file(p, "particle file")
    with open(p, "rb") as fh:
        head = fh.read(256).lstrip()
    if head.startswith(b"ITEM:"):
        return read_dump(p)
    if head.startswith((b"<?xml", b"<VTKFile")):
        return read_vtu(p, "vtu")
    if head.startswith(b"# vtk"):
        return read_vtu(p, "vtk")
    raise InputError(f"{p}: unknown particle file format (suffix {suffix or 'none'!r}); "
                     "expected a LIGGGHTS `dump custom` text file (.dump, .liggghts) or "
                     "`dump custom/vtk` output (.vtu)")
