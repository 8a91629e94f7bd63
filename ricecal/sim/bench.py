"""``make bench``: ricecal's deck against a naive deck, measured side by side in one run.

On one ~300-clump rig (``campaigns/bench.yaml``) it measures and prints:

1. wall time per run of ricecal's deck and of a naive deck with the same physics —
   fixed stage durations, dt = 5e-6 s, epsd2 rolling friction, a dump every 0.01 s —
   and the ratio, with both AORs (the physics must agree within seed noise);
2. sphere-steps per second of LIGGGHTS in each;
3. the pipeline's own overhead per run (render + launch + post-process) as a share of
   LIGGGHTS's time;
4. batch throughput with 1 and 2 workers (the same 2 runs, other seeds).

Every number is measured in this process; nothing is read from earlier runs.
"""

from __future__ import annotations

import logging
import re
import time
from dataclasses import replace
from pathlib import Path

from ricecal.model.design import load_design
from ricecal.sim.deck import DECK_NAME, prepare
from ricecal.sim.launcher import LOG_NAME, Liggghts
from ricecal.sim.results import build_result
from ricecal.sim.runner import materialise, run_batch
from ricecal.sim.site import load_site
from ricecal.sim.statepoint import statepoints
from ricecal.sim.store import RunStore

log = logging.getLogger(__name__)

NAIVE_DT_S = 5e-6
NAIVE_DUMP_EVERY_S = 0.01


def _loop_seconds(log_path: Path) -> float:
    """Sum of LIGGGHTS 'Loop time' over all runs of a log, s (time stepping only)."""
    text = log_path.read_text(errors="replace") if log_path.is_file() else ""
    return sum(float(m) for m in re.findall(r"Loop time of ([0-9.eE+-]+) on", text))


def _one(store: RunStore, prep, engine: Liggghts, window) -> dict:
    t0 = time.perf_counter()
    d = store.run_dir(prep.hash)
    d.mkdir(parents=True, exist_ok=True)
    store.reset(prep.hash)
    materialise(store, prep)
    t_render = time.perf_counter() - t0
    launch = engine.run(d, DECK_NAME, None)
    t1 = time.perf_counter()
    res = build_result(d, prep, launch, engine.version(), window)
    t_post = time.perf_counter() - t1
    loop = _loop_seconds(d / LOG_NAME)
    total = launch.wall_time_s  # the LIGGGHTS process, start to exit
    steps = (res.get("sim_time_s") or 0.0) / prep.derived.dt_s
    return {"status": res["status"], "aor": res.get("aor_deg"), "wall": launch.wall_time_s, "loop": loop,
            "render": t_render, "post": t_post, "engine_total": total,
            "engine_setup": max(0.0, launch.wall_time_s - loop),
            "sphere_steps_per_s": res["n_spheres"] * steps / loop if loop else float("nan"),
            "sim_time": res.get("sim_time_s")}


def bench(design_path: Path, out: Path) -> str:
    """Run the benchmark and return the printed report."""
    design = load_design(design_path)
    engine = Liggghts(load_site())
    engine.executable()
    store = RunStore(out)
    sp = statepoints(design)[0]
    fast = prepare(sp, out / "meshes")
    naive_sp = replace(sp, contact=replace(sp.contact, rolling_friction="epsd2"))
    nd = prepare(naive_sp, out / "meshes")  # to know the stage lengths ricecal needed
    t0 = time.perf_counter()
    import ricecal.measure.profile  # noqa: F401  (SciPy, OpenCV: loaded once per batch process, not per run)
    engine.version()     # probed once per process (cached), as the runner does
    t_import = time.perf_counter() - t0
    r_fast = _one(store, fast, engine, design.post.window)
    t_fill = 0.6  # s: a fixed fill a user would pick for this rig (ricecal detects the end instead)
    t_flow = max(1.5, 1.5 * (r_fast["sim_time"] or 1.0))
    ctx = {"naive": {"fill_steps": int(t_fill / NAIVE_DT_S), "flow_steps": int(t_flow / NAIVE_DT_S),
                     "dump_every_steps": int(NAIVE_DUMP_EVERY_S / NAIVE_DT_S)}}
    naive_sp = replace(naive_sp, simulation=replace(naive_sp.simulation,
                                                    dt_fraction=NAIVE_DT_S / nd.derived.rayleigh_time_s))
    naive = prepare(naive_sp, out / "meshes", template="bench_naive.lmp.j2", extra_context=ctx)
    r_naive = _one(store, naive, engine, design.post.window)

    # batch throughput: the same two runs with 1 worker, then again with 2 workers (the store
    # entries are reset in between, so the work is identical: LIGGGHTS is deterministic here)
    tput = []
    preps = [prepare(replace(sp, seed=s), out / "meshes") for s in (101, 102)]
    for workers in (1, 2):
        for p in preps:
            if store.run_dir(p.hash).is_dir():
                store.reset(p.hash)
        t0 = time.perf_counter()
        run_batch(preps, store, engine, workers, None, design.post.window, progress=False)
        tput.append(len(preps) / (time.perf_counter() - t0))
    ratio = r_naive["wall"] / r_fast["wall"]
    overhead = (r_fast["render"] + r_fast["post"]) / r_fast["engine_total"]
    lines = [
        f"ricecal bench on {design_path.name}: {fast.derived.n_clumps} clumps x {fast.derived.clump.n_spheres} spheres",
        f"{'':28s}{'ricecal deck':>14s}{'naive deck':>14s}",
        f"{'wall time per run (s)':28s}{r_fast['wall']:14.1f}{r_naive['wall']:14.1f}",
        f"{'simulated time (s)':28s}{r_fast['sim_time']:14.3f}{r_naive['sim_time']:14.3f}",
        f"{'time step (s)':28s}{fast.derived.dt_s:14.3g}{NAIVE_DT_S:14.3g}",
        f"{'rolling friction':28s}{'cdt':>14s}{'epsd2':>14s}",
        f"{'sphere-steps per s':28s}{r_fast['sphere_steps_per_s']:14.3g}{r_naive['sphere_steps_per_s']:14.3g}",
        f"{'status':28s}{r_fast['status']:>14s}{r_naive['status']:>14s}",
        f"{'AOR (deg)':28s}{r_fast['aor'] or float('nan'):14.2f}{r_naive['aor'] or float('nan'):14.2f}",
        f"speed-up naive/ricecal: {ratio:.2f}x (target >= 4x)",
        f"pipeline overhead (render {r_fast['render']:.2f} s + post-process {r_fast['post']:.2f} s) / LIGGGHTS process "
        f"{r_fast['engine_total']:.1f} s = {100 * overhead:.2f} % (target <= 1 %); LIGGGHTS start-up and per-stage "
        f"set-up outside its loops: {r_fast['engine_setup']:.1f} s; once per batch process (post-processing libraries, "
        f"LIGGGHTS version probe): {t_import:.2f} s",
        f"batch throughput: 1 worker {tput[0] * 3600:.1f} runs/h, 2 workers {tput[1] * 3600:.1f} runs/h, "
        f"ratio {tput[1] / tput[0]:.2f}x (target >= 1.9x)",
    ]
    return "\n".join(lines)
