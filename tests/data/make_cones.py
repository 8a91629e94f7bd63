"""Write the known-geometry cone fixtures ``cone_30deg.dump`` and ``cone_40deg.dump``.

Each file is one LIGGGHTS ``dump custom`` snapshot (``id type mol x y z radius``, SI
units, plate z = 0, axis x = y = 0) of equal spheres (radius 1 mm) filling a right
circular cone of the given base angle:

* a surface shell: rings of touching spheres whose centres lie on the inner parallel
  cone (distance r below the surface), so every shell sphere touches the cone surface
  and the pile's upper boundary is the cone surface up to bumps of < r between spheres;
* the interior: a slightly jittered hexagonal close-packed lattice, rotated about z so
  no lattice row lines up with the camera, clipped to >= 3 r inside the surface.

A correct silhouette and flank fit therefore return the cone angle. Deterministic
(fixed seed); run from anywhere:

    python tests/data/make_cones.py
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
RADIUS_M = 1.0e-3
#: angle (deg) -> base radius of the cone (m), chosen for ~2500-3000 spheres.
CONES = {30: 0.032, 40: 0.027}
SEED = 20240611


def cone_spheres(angle_deg: float, base_radius_m: float, r: float = RADIUS_M,
                 seed: int = SEED) -> np.ndarray:
    """Centres (N, 3), m, of HCP spheres of radius ``r`` inside the cone."""
    rng = np.random.default_rng(seed + int(angle_deg))
    tan_t = math.tan(math.radians(angle_deg))
    cos_t = math.cos(math.radians(angle_deg))
    height = base_radius_m * tan_t
    d = 2 * r
    dz = d * math.sqrt(2.0 / 3.0)
    n = int(base_radius_m / d) + 3
    i, j = np.meshgrid(np.arange(-n, n + 1), np.arange(-2 * n, 2 * n + 1), indexing="ij")
    base = np.column_stack([(i * d + (j % 2) * r).ravel(), (j * r * math.sqrt(3)).ravel()])
    alpha = math.radians(17.0)
    rot = np.array([[math.cos(alpha), -math.sin(alpha)], [math.sin(alpha), math.cos(alpha)]])
    shift = rng.uniform(-r, r, 2)
    out = []
    for k in range(int(height / dz) + 1):
        z = r + k * dz
        layer = base + (np.array([r, r / math.sqrt(3)]) if k % 2 else 0.0)
        xy = (layer + shift) @ rot.T
        rho = np.hypot(xy[:, 0], xy[:, 1])
        inside = (height - rho * tan_t - z) * cos_t >= 3 * r
        out.append(np.column_stack([xy[inside], np.full(inside.sum(), z)]))
    apex = height - r / cos_t  # vertex of the parallel cone holding the shell centres
    m = 0
    while True:
        rho = m * d * cos_t
        z = apex - rho * tan_t
        if z < r:
            break
        n_ring = max(1, int(2 * math.pi * rho / d))
        phi = rng.uniform(0, 2 * math.pi) + np.arange(n_ring) * 2 * math.pi / n_ring
        out.append(np.column_stack([rho * np.cos(phi), rho * np.sin(phi), np.full(n_ring, z)]))
        m += 1
    pts = np.vstack(out)
    pts += rng.uniform(-0.03 * r, 0.03 * r, pts.shape)
    pts[:, 2] = np.maximum(pts[:, 2], r)
    return pts


def write_dump(path: Path, pts: np.ndarray, r: float = RADIUS_M, timestep: int = 200000) -> None:
    """Write ``pts`` as a one-snapshot LIGGGHTS ``dump custom`` text file."""
    lines = ["ITEM: TIMESTEP", str(timestep), "ITEM: NUMBER OF ATOMS", str(len(pts)),
             "ITEM: BOX BOUNDS ff ff ff", "-0.06 0.06", "-0.06 0.06", "0 0.1",
             "ITEM: ATOMS id type mol x y z radius "]
    for k, (x, y, z) in enumerate(pts, start=1):
        lines.append(f"{k} 1 {k} {x:.6g} {y:.6g} {z:.6g} {r:g} ")
    path.write_text("\n".join(lines) + "\n")


def main() -> None:
    for angle, base in CONES.items():
        pts = cone_spheres(angle, base)
        path = HERE / f"cone_{angle}deg.dump"
        write_dump(path, pts)
        print(f"{path.name}: {len(pts)} spheres, {path.stat().st_size / 1e3:.0f} kB")


if __name__ == "__main__":
    main()
