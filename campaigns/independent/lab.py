"""An independent lab for testing ``ricecal diagnose`` on recordings ricecal did not make.

Everything a recording is made of is this file's own, written without ricecal's code:

- the **grain**: 5 spheres on the long axis whose radii follow the ellipsoid's mean cross-section
  (ricecal uses 9 spheres of another layout for the same L/B/T), its density set from a weighed
  thousand-kernel weight;
- the **rig**: its own funnel mesh (tube and cone, 40 facets round) and a **drop-out gate** (a plane
  under the outlet that vanishes at once; ricecal's gate slides sideways at 1 m/s);
- the **pour**: the whole fill inserted at once above the funnel, fixed stage times;
- the **camera**: a pinhole camera 400 mm in front of the pile, 8 mm above the plate and tilted
  down 2 degrees, grains drawn as shaded spheres far to near, a bright plate edge, a textured
  backdrop, vignetting, blur, noise and JPEG (ricecal draws orthographic discs);
- the **balance**: spheres counted below the outlet every 10 ms, with its own noise and 0.05 g
  readability. It carries the plate: a grain that rolls out of the lab's box (10 mm beyond the
  plate's edge) is lost and never weighed, and the recording says so (``balance: {weighs: plate}``).

It writes a recording folder (``recording.yaml``, ``photos/``, ``discharge/``) that says what a lab
would write down: grain size, the thousand-kernel weight, rig, camera scale, and that the gate's
opening was not timed. Usage::

    python campaigns/independent/lab.py CASE OUT_DIR [--repeats 3] [--liggghts liggghts] [--fill-g 4.9] [--tube-mm 10]
        [--outlet-height-mm 20] [--top-mm 60] [--spheres 5] [--base mu_rr=0.5 ...]

CASE is one of :data:`CASES` (``null`` has no concealed physics; the others conceal one effect).
The truth of a case is printed and written to ``OUT_DIR/truth.json`` (outside the recording).
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import string
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import yaml

HERE = Path(__file__).resolve().parent
DECK = HERE / "lab.lmp"

# the rice and rig (the shipped diagnose bench: 4.9 g of HWR, outlet 15 mm, 20 mm above the plate)
GRAIN_MM = (6.83, 1.98, 1.70)
RIG = {"outlet_diameter_mm": 15.0, "tube_length_mm": 10.0, "outlet_height_mm": 20.0, "cone_half_angle_deg": 30.0,
       "top_diameter_mm": 60.0, "plate_radius_mm": 60.0}
KERNEL_MG = 16.9        # this lab's weighed kernel (thousand-kernel weight 16.9 g)

# the physics of each case: the base model's family (Hertz, cdt rolling) at one setting, plus the
# concealed effect; plate values default to the steel's
BASE = {"nu": 0.25, "G": 2.375e6, "e_rr": 0.4, "e_rs": 0.45, "mu_rr": 0.6, "mu_rs": 0.45, "mur_rr": 0.05,
        "mur_rs": 0.055, "cohesion": 0.0}
CASES = {
    "null": {},
    "plate": {"mu_rp": 0.15},                        # a slippery plate (in ricecal's catalogue)
    "cohesion": {"cohesion": 40000.0},               # moist grains (in the catalogue), as the synth "moist" case
    "bouncy": {"e_rr": 0.85, "e_rs": 0.85},          # very elastic grains: not in the catalogue
    "wet": {"cohesion": 80000.0},                    # wetter grains: twice the cohesion (above the catalogue's bound)
    "wall": {"mu_rs": 0.9, "mu_rp": 0.45},           # a rough funnel and gate, the plate smooth (in the catalogue)
}
#: What each case conceals, in words (its truth file says it; the recording does not).
CONCEALED = {
    "null": "nothing (the base model's physics, the lab's own clump, gate, camera and balance)",
    "plate": "rice-plate friction 0.15 (the funnel's steel 0.45)",
    "cohesion": "sjkr cohesion 40 kJ/m^3, rice-rice and rice-steel",
    "bouncy": "restitution 0.85 rice-rice and rice-steel (the base 0.4 / 0.45); not in the catalogue",
    "wet": "sjkr cohesion 80 kJ/m^3, rice-rice and rice-steel",
    "wall": "rice-steel friction 0.9 in the funnel and gate (the plate 0.45)",
}
SEEDS = (10007, 10009, 10037, 10039, 10061)
#: Spheres of the lab's clump (``--spheres``; a list so that main() can set it).
SPHERES = [5]
#: The camera: distance in front of the pile axis and height above the plate, mm; pitch down, deg.
DIST_MM, CAM_Z_MM, TILT_DEG = 400.0, 8.0, 2.0


def clump(length, width, thickness, n=5):
    """Sphere centres on the long axis (x) and radii: the ellipsoid's mean cross-section radius there."""
    a, rb = length / 2.0, math.sqrt(width * thickness) / 2.0
    x = np.linspace(-0.62 * a, 0.62 * a, n)
    r = rb * np.sqrt(1.0 - (x / a) ** 2) * 1.04
    return x, r


def funnel_stl(path, rig, n=40):
    """ASCII STL (mm) of the tube and the cone, open at both ends."""
    r0, h0 = rig["outlet_diameter_mm"] / 2, rig["outlet_height_mm"]
    h1 = h0 + rig["tube_length_mm"]
    r2 = rig["top_diameter_mm"] / 2
    h2 = h1 + (r2 - r0) / math.tan(math.radians(rig["cone_half_angle_deg"]))
    rings = [(r0, h0), (r0, h1), (r2, h2)]
    facets = []
    for (ra, za), (rb, zb) in zip(rings[:-1], rings[1:]):
        for k in range(n):
            t0, t1 = 2 * math.pi * k / n, 2 * math.pi * (k + 1) / n
            p = [(ra * math.cos(t0), ra * math.sin(t0), za), (ra * math.cos(t1), ra * math.sin(t1), za),
                 (rb * math.cos(t1), rb * math.sin(t1), zb), (rb * math.cos(t0), rb * math.sin(t0), zb)]
            facets += [(p[0], p[1], p[2]), (p[0], p[2], p[3])]
    lines = ["solid funnel"]
    for tri in facets:
        a, b, c = (np.array(v) for v in tri)
        nrm = np.cross(b - a, c - a)
        nrm = nrm / (np.linalg.norm(nrm) or 1.0)
        lines += [f"facet normal {nrm[0]:.6e} {nrm[1]:.6e} {nrm[2]:.6e}", "outer loop",
                  *[f"vertex {v[0]:.6e} {v[1]:.6e} {v[2]:.6e}" for v in tri], "endloop", "endfacet"]
    lines.append("endsolid funnel")
    Path(path).write_text("\n".join(lines) + "\n")
    return h2


def deck(run_dir, physics, seed, fill_g):
    """Write clump.txt, funnel.stl and in.lab into ``run_dir``; return the run's numbers."""
    x, r = clump(*GRAIN_MM, n=SPHERES[0])
    vol_mm3 = _union_volume(x, r)
    rho = KERNEL_MG * 1e-6 / (vol_mm3 * 1e-9)
    n_clumps = int(round(fill_g * 1e3 / KERNEL_MG))
    (run_dir / "clump.txt").write_text("".join(f"{xi * 1e-3:.6e} 0.0 0.0 {ri * 1e-3:.6e}\n" for xi, ri in zip(x, r)))
    top = funnel_stl(run_dir / "funnel.stl", RIG)
    r_min = float(r.min()) * 1e-3
    G, nu = physics["G"], physics["nu"]
    t_rayleigh = math.pi * r_min * math.sqrt(rho / G) / (0.1631 * nu + 0.8766)
    dt = 0.2 * t_rayleigh
    bound = GRAIN_MM[0] / 2 * 1e-3
    pour_r = RIG["top_diameter_mm"] / 2 * 1e-3 - bound - 1e-3
    pour_h = n_clumps * (4 / 3 * math.pi * bound ** 3) / (0.22 * math.pi * pour_r ** 2) + 2 * bound
    zlo = top * 1e-3 + 2e-3
    coh = physics["cohesion"]
    p = {**{k: physics.get(k, physics[k.replace("rp", "rs")] if "rp" in k else None)
            for k in ("e_rr", "e_rs", "mu_rr", "mu_rs", "mur_rr", "mur_rs")},
         "e_rp": physics.get("e_rp", physics["e_rs"]), "mu_rp": physics.get("mu_rp", physics["mu_rs"]),
         "mur_rp": physics.get("mur_rp", physics["mur_rs"])}
    fill = {"half": f"{RIG['plate_radius_mm'] * 1e-3 + 0.01:.4f}", "zmax": f"{zlo + pour_h + 0.01:.4f}",
            "skin": f"{max(r_min, 2e-4):.4e}", "E_rice": f"{2 * G * (1 + nu):.6e}", "nu_rice": nu,
            "cohesion_fix": ("fix m6 all property/global cohesionEnergyDensity peratomtypepair 3 " + " ".join(
                [f"{coh:g}"] * 9)) if coh else "", "cohesion_kw": "cohesion sjkr" if coh else "",
            "dt": f"{dt:.4e}", "gate_z": f"{RIG['outlet_height_mm'] * 1e-3 - 0.5e-3:.5f}", "rho": f"{rho:.3f}",
            "nspheres": len(x), "pour_r": f"{pour_r:.5f}", "pour_zlo": f"{zlo:.5f}",
            "pour_zhi": f"{zlo + pour_h:.5f}", "seed": seed, "n_clumps": n_clumps,
            "below_z": f"{RIG['outlet_height_mm'] * 1e-3 - 1e-3:.5f}", "fill_steps": int(round(1.2 / dt)),
            "balance_steps": int(round(0.002 / dt)), "flow_steps": int(round(2.0 / dt)), **p}
    text = string.Template(DECK.read_text()).safe_substitute({k: str(v) for k, v in fill.items()})
    (run_dir / "in.lab").write_text(text)
    return {"dt_s": dt, "n_clumps": n_clumps, "density_kg_m3": rho, "grain_mg": KERNEL_MG, "spheres": len(x)}


def _union_volume(x, r, n=4000):
    """Volume of the union of spheres on one axis, mm^3 (midpoint rule along the axis)."""
    xs = np.linspace((x - r).min(), (x + r).max(), n)
    rho2 = np.max(np.clip(r[None, :] ** 2 - (xs[:, None] - x[None, :]) ** 2, 0, None), axis=1)
    return float(np.pi * rho2.sum() * (xs[1] - xs[0]))


def read_final(path):
    """Spheres of a LIGGGHTS text dump: (n, 4) x y z r in mm."""
    lines = Path(path).read_text().splitlines()
    i = next(k for k, ln in enumerate(lines) if ln.startswith("ITEM: ATOMS"))
    cols = lines[i].split()[2:]
    data = np.array([[float(v) for v in ln.split()] for ln in lines[i + 1:] if ln.strip()])
    pick = [cols.index(c) for c in ("x", "y", "z", "radius")]
    return data[:, pick] * 1e3


def photograph(spheres, rng, mm_per_px=0.1, size=(1000, 520)):
    """A pinhole camera's photo of the pile (grey uint8) and the image row of the plate at the axis.

    The camera stands ``DIST_MM`` in front of the axis, ``CAM_Z_MM`` above the plate, pitched down by
    ``TILT_DEG``; ``mm_per_px`` holds in the plane of the pile axis. Spheres are drawn far to near as
    shaded discs; the plate's top and its front edge are drawn, then lens and sensor effects.
    """
    w, h = size
    t = math.radians(TILT_DEG)
    fwd, up = np.array([0.0, math.cos(t), -math.sin(t)]), np.array([0.0, math.sin(t), math.cos(t)])
    cam = np.array([0.0, -DIST_MM, CAM_Z_MM])
    F = DIST_MM / mm_per_px

    def project(p):
        d = np.atleast_2d(p) - cam
        depth = d @ fwd
        return w / 2 + F * d[:, 0] / depth, -F * (d @ up) / depth, depth
    _, v_axis0, _ = project([0.0, 0.0, 0.0])
    shift = 0.8 * h - v_axis0[0]                          # the plate at the axis on row 0.8 h

    yy, xx = np.mgrid[0:h, 0:w]
    img = (200 + 12 * np.sin(xx / 37.0) * np.cos(yy / 23.0)).astype(np.float32)   # textured backdrop
    rim = np.array([[RIG["plate_radius_mm"] * math.cos(a), RIG["plate_radius_mm"] * math.sin(a), 0.0]
                    for a in np.linspace(0, 2 * math.pi, 90, endpoint=False)])
    ur, vr, _ = project(rim)
    cv2.fillPoly(img, [np.round(np.column_stack([ur, vr + shift]) * 8).astype(np.int32)], 172.0, cv2.LINE_AA, 3)
    front = np.array([[x, -math.sqrt(max(RIG["plate_radius_mm"] ** 2 - x * x, 0)), z]
                      for z in (0.0, -3.0) for x in np.linspace(-RIG["plate_radius_mm"], RIG["plate_radius_mm"], 60)])
    uf, vf, _ = project(front)
    edge = np.column_stack([np.r_[uf[:60], uf[60:][::-1]], np.r_[vf[:60], vf[60:][::-1]] + shift])
    cv2.fillPoly(img, [np.round(edge * 8).astype(np.int32)], 140.0, cv2.LINE_AA, 3)
    s = spheres[spheres[:, 2] < RIG["outlet_height_mm"] - 1.0]   # what lies on the plate
    u, v, depth = project(s[:, :3])
    rad = F * s[:, 3] / depth
    for k in np.argsort(-depth):                          # far to near
        shade = 60.0 + 35.0 * min(max((s[k, 1] + 40.0) / 80.0, 0.0), 1.0)
        c = (int(round(u[k] * 8)), int(round((v[k] + shift) * 8)))
        cv2.circle(img, c, max(1, int(round(rad[k] * 8))), shade, -1, cv2.LINE_AA, 3)
        hl = (int(round((u[k] - 0.3 * rad[k]) * 8)), int(round((v[k] + shift - 0.3 * rad[k]) * 8)))
        cv2.circle(img, hl, max(1, int(round(0.35 * rad[k] * 8))), shade + 20.0, -1, cv2.LINE_AA, 3)
    cy, cx = h / 2, w / 2
    img *= 1 - 0.12 * (((xx - cx) / cx) ** 2 + ((yy - cy) / cy) ** 2)
    img = cv2.GaussianBlur(img, (0, 0), 1.1) + rng.normal(0, 5.0, img.shape)
    ok, buf = cv2.imencode(".jpg", np.clip(img, 0, 255).astype(np.uint8), [cv2.IMWRITE_JPEG_QUALITY, 70])
    return cv2.imdecode(buf, cv2.IMREAD_GRAYSCALE), 0.8 * h


def balance(run_dir, n_spheres_per_grain, rng):
    """The balance record: t from the gate's drop, grams below the outlet, noise and readability."""
    rows = [ln.split() for ln in (run_dir / "balance.txt").read_text().splitlines()
            if ln.strip() and not ln.startswith("#") and not ln.startswith("t_s")]
    t = np.array([float(a) for a, _ in rows])
    m = np.array([float(b) for _, b in rows]) / n_spheres_per_grain * KERNEL_MG * 1e-3
    t = t - t[0]
    keep = np.arange(0, len(t), 5)                         # every 10 ms
    t, m = t[keep], m[keep] + rng.normal(0, 0.02, keep.size)
    return t, np.round(m / 0.05) * 0.05


def run_case(case, out, repeats=3, liggghts="liggghts", fill_g=4.9, work=None, base=None):
    physics = {**BASE, **(base or {}), **CASES[case]}
    out = Path(out)
    work = Path(work or out.parent / f"{out.name}-runs")
    for d in (out / "photos", out / "discharge"):
        d.mkdir(parents=True, exist_ok=True)
    photos, curves, info = [], [], None
    for i, seed in enumerate(SEEDS[:repeats], start=1):
        run_dir = work / f"repeat{i}"
        run_dir.mkdir(parents=True, exist_ok=True)
        info = deck(run_dir, physics, seed, fill_g)
        if not (run_dir / "final.dump").is_file():
            subprocess.run([*liggghts.split(), "-in", "in.lab", "-log", "log.lab", "-echo", "none"],
                           cwd=run_dir, check=True, stdout=subprocess.DEVNULL)
        rng = np.random.default_rng(seed)
        img, _ = photograph(read_final(run_dir / "final.dump"), rng)
        cv2.imwrite(str(out / f"photos/repeat{i}.jpg"), img, [cv2.IMWRITE_JPEG_QUALITY, 95])
        t, m = balance(run_dir, info["spheres"], rng)
        (out / f"discharge/repeat{i}.csv").write_text("t_s,mass_g\n" + "".join(f"{a:.4f},{b:.3f}\n"
                                                                              for a, b in zip(t, m)))
        photos.append(f"photos/repeat{i}.jpg")
        curves.append(f"discharge/repeat{i}.csv")
    doc = {"sample": "HWR", "grain": dict(zip(("length_mm", "width_mm", "thickness_mm"), GRAIN_MM)),
           "fill_mass_g": fill_g, "rig": RIG, "camera": {"view": "front", "mm_per_px": 0.1},
           "photos": photos, "discharge": curves, "thousand_kernel_weight_g": KERNEL_MG, "gate": "unknown",
           "balance": {"weighs": "plate"}}
    (out / "recording.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    truth = {"case": case, "concealed": CONCEALED[case], "physics": physics, **info, "seeds": list(SEEDS[:repeats]),
             **({"base_changed": dict(base)} if base else {})}
    (out.parent / f"{out.name}-truth.json").write_text(json.dumps(truth, indent=1))
    return truth


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("case", choices=sorted(CASES))
    ap.add_argument("out_dir")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--liggghts", default="liggghts")
    ap.add_argument("--fill-g", type=float, default=4.9)
    ap.add_argument("--tube-mm", type=float, default=RIG["tube_length_mm"],
                    help="tube length of the funnel, mm (a check recording on another rig)")
    ap.add_argument("--outlet-height-mm", type=float, default=RIG["outlet_height_mm"],
                    help="height of the outlet above the plate, mm")
    ap.add_argument("--top-mm", type=float, default=RIG["top_diameter_mm"],
                    help="diameter of the funnel's top, mm (a larger fill needs a larger funnel)")
    ap.add_argument("--spheres", type=int, default=SPHERES[0],
                    help="spheres of the lab's clump on its long axis (default 5; the physics test of two decks)")
    ap.add_argument("--base", action="append", default=[], metavar="KEY=VALUE",
                    help=f"change the base physics every case starts from (repeatable; keys {', '.join(BASE)}); "
                         "the case's own effect still applies on top")
    a = ap.parse_args(argv)
    base = {}
    for item in a.base:
        key, _, value = item.partition("=")
        if key not in BASE or not value:
            sys.exit(f"--base {item}: give KEY=VALUE with KEY one of {', '.join(BASE)}")
        try:
            base[key] = float(value)
        except ValueError:
            sys.exit(f"--base {item}: {value!r} is not a number")
    RIG.update(tube_length_mm=a.tube_mm, outlet_height_mm=a.outlet_height_mm, top_diameter_mm=a.top_mm)
    if a.spheres < 2:
        sys.exit(f"--spheres must be at least 2, got {a.spheres}")
    SPHERES[0] = a.spheres
    if shutil.which(a.liggghts.split()[0]) is None:
        sys.exit(f"{a.liggghts}: not found")
    print(json.dumps(run_case(a.case, a.out_dir, a.repeats, a.liggghts, a.fill_g, base=base), indent=1))


if __name__ == "__main__":
    main()
