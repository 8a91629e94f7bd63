"""Command line: ``ricecal run``, ``ricecal analyze``, ``ricecal measure``, ``ricecal synth``,
``ricecal paper-compare``, ``ricecal stability``.

Errors print one line and exit non-zero (2 bad input, 3 failed run); ``--debug``
shows the traceback. No ``sys.exit`` below this module.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
from pathlib import Path
from typing import Sequence

from ricecal import __version__
from ricecal.errors import InputError, RicecalError, RunError

log = logging.getLogger("ricecal")

#: What ``--timeout`` limits (:mod:`ricecal.sim.launcher`).
TIMEOUT_HELP = "limit on a run's CPU time per rank, s (a run waiting for a busy core is not killed for it)"


def _check_workers_timeout(args: argparse.Namespace) -> None:
    """``--workers`` and ``--timeout`` of the commands that run LIGGGHTS (run, synth, diagnose)."""
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be a whole number >= 1, got {args.workers}")
    if args.timeout is not None and not (math.isfinite(args.timeout) and args.timeout > 0):
        raise InputError(f"--timeout must be a positive number of seconds per run, got {args.timeout}")


def _cmd_run(args: argparse.Namespace) -> int:
    from ricecal.model.design import load_design
    from ricecal.sim.launcher import Liggghts
    from ricecal.sim.runner import run_design, summarise
    from ricecal.sim.site import load_site

    _check_workers_timeout(args)
    design = load_design(args.design)
    from ricecal.calibrate.timestep import time_step_warning

    if (warning := time_step_warning(design)) is not None:
        log.warning("%s", warning)
    site = load_site()
    workers = args.workers or site.workers
    engine = Liggghts(site)
    if design.extra.get("campaign") is not None and not args.dry_run:
        from ricecal.calibrate.chain import run_campaign  # the calibration chain (stage by stage)

        return run_campaign(design, engine, workers, timeout_s=args.timeout or site.timeout_s,
                            progress=not args.no_progress, say=print,
                            warn=lambda line: print(line, file=sys.stderr))
    executor = None
    if site.executor != "local" and not args.dry_run:
        from ricecal.sim.executors import make_executor

        executor = make_executor(site, workers)
    try:
        records = run_design(design, engine, workers, timeout_s=args.timeout or site.timeout_s,
                             dry_run=args.dry_run, retry_failed=args.retry_failed, progress=not args.no_progress,
                             executor=executor)
    finally:
        if executor is not None:
            executor.close()
    if args.dry_run:
        for rec in records:
            print(f"{rec.prepared.hash}  {rec.run_dir / 'in.deck'}  ({rec.prepared.derived.n_clumps} grains, "
                  f"dt {rec.prepared.derived.dt_s:.3g} s)")
        return 0
    print(summarise(records))
    print(f"results: {design.output_dir / 'results.csv'}")
    bad = [r for r in records if (r.result or {}).get("status") in ("failed", "timeout")]
    if bad:
        first = bad[0].result or {}
        why = " ".join(str(first.get("error", "")).split())  # one line, whatever LIGGGHTS printed
        print(f"ricecal: {len(bad)} run(s) failed; first: {bad[0].run_dir}: {why}", file=sys.stderr)
        return 3
    return 0


def _cmd_analyze(args: argparse.Namespace) -> int:
    from ricecal.calibrate.analysis import analyze_file

    result = analyze_file(args.table, design=args.design, response=args.response)
    if args.json:
        print(json.dumps(result.to_dict(), indent=2))
    else:
        print(result.to_text())
    return 0


def _cmd_measure(args: argparse.Namespace) -> int:
    from ricecal.measure.photos import measure_command

    print(measure_command(args.paths, mm_per_px=args.mm_per_px, as_json=args.json, out_dir=args.out))
    return 0


def _cmd_init(args: argparse.Namespace) -> int:
    from ricecal.resources import init_examples

    written = init_examples(args.dir, force=args.force)
    print(f"{len(written)} example designs in {written[0].parent}; try: ricecal run {written[0]} --dry-run")
    return 0


def _cmd_reference(args: argparse.Namespace) -> int:
    from ricecal.reference import write_reference

    for path in write_reference(args.out):
        print(path)
    return 0


def _speed_engines(args: argparse.Namespace):
    from dataclasses import replace

    from ricecal.sim.launcher import Liggghts
    from ricecal.sim.site import load_site

    site = load_site()
    serial = Liggghts(replace(site, ranks=1))
    mpi = Liggghts(replace(site, ranks=args.ranks)) if args.ranks and args.ranks > 1 else None
    return site, serial, mpi


def _cmd_bench_full(args: argparse.Namespace) -> int:
    from ricecal.fileio import atomic_write
    from ricecal.model.design import load_design
    from ricecal.sim.speed import bench_full, bench_full_text

    _, serial, mpi = _speed_engines(args)
    designs = [load_design(p) for p in args.designs]
    table = bench_full(designs, serial, mpi)
    print(bench_full_text(table))
    out = designs[0].output_dir / "bench-full.csv"
    atomic_write(out, table.to_csv(index=False))
    print(f"table: {out}")
    return 0 if (table["status"] == "ok").all() else 3


def _cmd_speed_check(args: argparse.Namespace) -> int:
    from ricecal.fileio import atomic_write
    from ricecal.model.design import load_design
    from ricecal.sim.speed import speed_check, speed_check_text

    site, serial, mpi = _speed_engines(args)
    design = load_design(args.design)
    runs = speed_check(design, serial, args.workers or site.workers, mpi, options=args.options)
    print(speed_check_text(runs))
    out = design.output_dir / "speed-check.csv"
    atomic_write(out, runs.to_csv(index=False))
    print(f"runs: {out}")
    return 0


def _cmd_dt_study(args: argparse.Namespace) -> int:
    from ricecal.calibrate.dtstudy import curves_png, dt_markdown, dt_study, dt_table
    from ricecal.fileio import atomic_write
    from ricecal.model.design import load_design
    from ricecal.sim.launcher import Liggghts
    from ricecal.sim.site import load_site

    site = load_site()
    design = load_design(args.design)
    runs = dt_study(design, args.dt, Liggghts(site), args.workers or site.workers,
                    progress=args.progress, timeout_s=args.timeout, stored_only=args.stored_only)
    out = Path(args.out) if args.out else design.output_dir / "dt-study"
    out.mkdir(parents=True, exist_ok=True)
    atomic_write(out / "runs.csv", runs.to_csv(index=False))
    failed = runs[~runs["status"].isin(["ok", "not run yet"])]
    if not (runs["status"] == "ok").any():
        if failed.empty:
            raise InputError(f"dt-study: none of the {len(runs)} runs is in {design.output_dir} yet: run "
                             f"'ricecal dt-study {args.design}' without --stored-only (or 'ricecal restore' its records)")
        raise RunError(f"dt-study: none of the {len(runs)} runs finished ({failed['status'].iloc[0]}); "
                       f"see {design.output_dir}/<hash>/log.liggghts")
    table = dt_table(runs)
    atomic_write(out / "table.csv", table.to_csv(index=False))
    text = dt_markdown(table)
    atomic_write(out / "table.md", text + "\n")
    fig = curves_png(runs, design.output_dir, out / "discharge.png")
    print(text)
    print(f"tables: {out}/runs.csv, table.csv, table.md" + (f"; figure: {fig}" if fig else ""))
    waiting = int((runs["status"] == "not run yet").sum())
    if waiting:
        print(f"{waiting} of {len(runs)} runs not run yet: the table holds the {len(runs) - waiting} finished")
    return 0 if failed.empty else 3


def _cmd_export(args: argparse.Namespace) -> int:
    from ricecal.calibrate.export import export_material
    from ricecal.model.design import load_design

    design = load_design(args.design)
    ex = export_material(design, args.out, from_campaign=args.from_campaign)
    print(ex.doc["provenance"])
    for path in (ex.include, ex.clump, ex.json):
        print(path)
    if ex.verify is not None:
        print(f"{ex.verify}  (ricecal run {ex.verify} reruns one verification seed of this point)")
    return 0


def _cmd_remeasure(args: argparse.Namespace) -> int:
    from ricecal.model.design import DEFAULT_VIEWS
    from ricecal.sim.remeasure import remeasure_store

    target = Path(args.target)
    if target.is_dir():
        root, window, views = target, None, args.views
    else:
        from ricecal.model.design import load_design

        design = load_design(target)
        root, window, views = design.output_dir, design.post.window, args.views or design.post.views
        if not root.is_dir():
            raise InputError(f"{target}: its run store {root} does not exist yet; run the design first, or give a "
                             "records folder (e.g. docs/calibration/hwr/runs)")
    if args.window is not None:
        window = tuple(args.window)
    if views is not None and not 1 <= views <= 360:
        raise InputError(f"--views {views}: give a whole number of camera azimuths from 1 to 360")
    recs = remeasure_store(root, window, views or DEFAULT_VIEWS, progress=not args.no_progress)
    kept = sum(r.source != "pile.npz" for r in recs)
    moved = [r for r in recs if r.front_changed]
    from ricecal.sim.remeasure import without_pile

    old = without_pile(root)
    print(f"{len(recs)} run(s) measured again in {root} ({views or DEFAULT_VIEWS} views)"
          + (f"; {kept} pile(s) kept from final.dump" if kept else "")
          + (f"; {old} run(s) recorded before piles were kept left as they were" if old else ""))
    if moved and args.window is None:
        print(f"front view moved in {len(moved)} run(s) (e.g. {moved[0].hash}: {moved[0].front_before} -> "
              f"{moved[0].front_after:.4f} deg): their kept pile is not the one they were measured on")
    elif not moved:
        print("front view unchanged in every run")
    return 0


def _cmd_compare_responses(args: argparse.Namespace) -> int:
    from ricecal.calibrate.responses import compare_responses
    from ricecal.model.design import load_design

    design = load_design(args.design)
    if not Path(args.records).is_dir():
        raise InputError(f"{args.records}: no such records folder; give the runs folder `ricecal archive` wrote "
                         "(e.g. docs/calibration/dwr/runs)")
    res = compare_responses(design, args.records, args.out)
    print(res.to_markdown())
    if args.out:
        print(f"tables: {args.out}/scatter.csv, ccd.csv, cost.csv; comparison.md")
    return 0


def _cmd_second_measurement(args: argparse.Namespace) -> int:
    from ricecal.calibrate.second import second_measurement_markdown

    from ricecal.calibrate.second import update_markdown

    _records_folders(args.records)
    text = "\n".join(second_measurement_markdown(f, Path(f).name.upper()) for f in args.records)
    return _print_or_update(text, args.update, update_markdown)


def _records_folders(folders: Sequence[str]) -> None:
    """Refuse a records folder that does not exist (second-measurement, beverloo)."""
    for folder in folders:
        if not Path(folder).is_dir():
            raise InputError(f"{folder}: no such records folder; give a rice's records (e.g. docs/calibration/hwr)")


def _print_or_update(text: str, update: str | None, updater) -> int:
    """Print a generated Markdown block, or put it between the markers of ``update`` with ``updater``."""
    if update:
        print(f"{update}: {'updated' if updater(update, text) else 'unchanged'}")
    else:
        print(text, end="")
    return 0


def _cmd_beverloo(args: argparse.Namespace) -> int:
    from ricecal.paper.beverloo import beverloo_markdown, update_markdown

    _records_folders(args.records)
    return _print_or_update(beverloo_markdown(args.records), args.update, update_markdown)


def _cmd_archive(args: argparse.Namespace) -> int:
    from ricecal.model.design import load_design
    from ricecal.sim.store import RunStore, archive_runs

    design = load_design(args.design)
    written = archive_runs(RunStore(design.output_dir), args.dest)
    print(f"{len(written)} run record(s) written to {args.dest}")
    return 0


def _cmd_restore(args: argparse.Namespace) -> int:
    from ricecal.model.design import load_design
    from ricecal.sim.store import RunStore, restore_runs

    design = load_design(args.design)
    restored = restore_runs(args.src, RunStore(design.output_dir))
    print(f"{len(restored)} archived run(s) restored into {design.output_dir}; `ricecal run {args.design}` skips them")
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from ricecal.calibrate.chain import run_campaign
    from ricecal.calibrate.spec import campaign_dir
    from ricecal.model.design import load_design

    design = load_design(args.design)
    if design.extra.get("campaign") is None:
        raise InputError(f"{args.design}: no campaign: section; ricecal report builds a campaign's report "
                         "(a design without one has its results.csv from ricecal run)")
    truth = None
    if args.truth:   # a proof case: the truth design the recording was synthesised from, set beside the answer
        tdesign = load_design(args.truth)
        if len(tdesign.seeds) < 1 or tdesign.extra.get("campaign") is not None:
            raise InputError(f"{args.truth}: --truth takes the truth design of ricecal synth (one set of factors), "
                             "not a campaign")
        truth = tdesign.factors.to_dict()
    run_campaign(design, None, 1, progress=False, say=print, warn=print, stored_only=True, out=args.out,
                 truth=truth)
    from ricecal.paper.settings import VARIETIES
    from ricecal.paper.statistics import write_beside

    if design.sample.label in VARIETIES:  # one of the paper's rices: its Tables 5 and 9 beside ours
        path = write_beside(args.out or campaign_dir(design), design.sample.label)
        if path is not None:
            print(f"beside the paper: {path}")
    return 0


def _cmd_status(args: argparse.Namespace) -> int:
    from ricecal.calibrate.status import status
    from ricecal.model.design import load_design
    from ricecal.sim.site import load_site

    design = load_design(args.design)
    workers = args.workers or load_site().workers
    if args.dt and design.extra.get("campaign") is not None:
        raise InputError(f"status --dt counts a time-step study's runs; {args.design} is a campaign")
    print(status(design, dt_fractions=args.dt or ()).text(workers=workers))
    return 0


def _cmd_bench_adaptive(args: argparse.Namespace) -> int:
    from ricecal.calibrate.replication import Scatter, compare_replication, replication_text, residuals_from
    from ricecal.fileio import atomic_write

    if args.realisations < 1 or not args.noise_sd > 0 or args.budget < 12:
        raise InputError("--realisations must be >= 1, --noise-sd > 0 (deg) and --budget >= 12 (6 starts, "
                         "1 search run, 5 verification runs)")
    if args.scatter == "residuals":
        if not args.residuals:
            raise InputError("--scatter residuals needs --residuals RUNS.csv (a campaign's runs.csv, e.g. "
                             "docs/calibration/dwr/runs.csv)")
        pool = residuals_from(args.residuals)
    elif args.residuals:
        raise InputError("--residuals is read only with --scatter residuals")
    else:
        pool = ()
    scatter = Scatter(args.scatter, args.noise_sd, pool)
    table = compare_replication(args.realisations, args.noise_sd, budget=args.budget, progress=not args.no_progress,
                                scatter=scatter)
    print(replication_text(table, args.noise_sd, scatter=scatter))
    if args.out:
        atomic_write(args.out, table.to_csv(index=False))
        print(f"searches: {args.out}")
    return 0


def _cmd_bench_refine(args: argparse.Namespace) -> int:
    from ricecal.calibrate.bench_refine import compare_refinement, refinement_text
    from ricecal.fileio import atomic_write

    table = compare_refinement(args.realisations, args.noise_sd, args.refine, args.replicates, tuple(args.bump),
                               progress=not args.no_progress)
    print(refinement_text(table, args.noise_sd, args.refine, args.replicates))
    if args.out:
        atomic_write(args.out, table.to_csv(index=False))
        print(f"campaigns: {args.out}")
    return 0


def _cmd_bench_futility(args: argparse.Namespace) -> int:
    from ricecal.calibrate.bench_futility import compare_futility, futility_summary, futility_text
    from ricecal.fileio import atomic_write

    table = compare_futility(tuple(args.true_error), args.noise_sd, args.replicates, args.max_replicates,
                             tuple(args.futility), args.realisations, args.target, args.seed)
    summary = futility_summary(table)
    print(futility_text(summary, args.noise_sd, args.replicates, args.max_replicates, args.realisations, args.target))
    if args.out:
        atomic_write(args.out, summary.to_csv(index=False))
        print(f"summary: {args.out}")
    return 0


def _cmd_bench_centre(args: argparse.Namespace) -> int:
    from ricecal.calibrate.bench_centre import centre_summary, centre_text, compare_centres
    from ricecal.fileio import atomic_write

    summary = centre_summary(compare_centres(args.realisations, args.steps, args.seed))
    print(centre_text(summary))
    if args.out:
        atomic_write(args.out, summary.to_csv(index=False))
        print(f"summary: {args.out}")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    import tempfile
    from pathlib import Path

    from ricecal.sim.bench import bench

    if args.out:
        print(bench(Path(args.design), Path(args.out)))
    else:
        with tempfile.TemporaryDirectory(prefix="ricecal-bench-") as tmp:
            print(bench(Path(args.design), Path(tmp)))
    return 0


def _cmd_diagnose_index(args: argparse.Namespace) -> int:
    from ricecal.diagnose.report import write_index

    print(write_index(args.docs_dir, args.truth_dir, args.cases))
    return 0


def _cmd_calibrated_readme(args: argparse.Namespace) -> int:
    from ricecal.paper.calibrated import update_readme

    folders = {rice: Path(args.records) / rice.lower() for rice in ("HWR", "DWR")}
    changed = update_readme(args.readme, folders)
    print(f"{args.readme}: calibrated parameters {'updated' if changed else 'unchanged'}")
    return 0


def _cmd_synth(args: argparse.Namespace) -> int:
    from ricecal.diagnose.synth import synth_command

    _check_workers_timeout(args)
    path, n = synth_command(args.truth, args.out_dir, workers=args.workers, timeout_s=args.timeout,
                            progress=not args.no_progress)
    print(f"recording of {n} repeat(s): {path}")
    return 0


def _cmd_diagnose(args: argparse.Namespace) -> int:
    from ricecal.diagnose.report import diagnose_command

    _check_workers_timeout(args)
    dx, report = diagnose_command(args.recording, args.design, args.out, workers=args.workers,
                                  timeout_s=args.timeout, progress=not args.no_progress, checks=tuple(args.check),
                                  probe_all=args.probe_all)
    print(dx.verdict.text)
    print(f"where: {dx.located}")
    print(f"report: {report}")
    return 0


def _cmd_predict(args: argparse.Namespace) -> int:
    from ricecal.diagnose.predict import predict_command

    _check_workers_timeout(args)
    for p, report in predict_command(args.recordings, args.design, args.out, workers=args.workers,
                                     timeout_s=args.timeout, progress=not args.no_progress):
        c_s, m_s, p_s = p.chi2("scalar")
        c_p, m_p, _ = p.chi2("profile")
        z = p.scalars()["z"]
        worst = z.abs().idxmax() if z.notna().any() else None
        print(f"{p.recording.folder.name}: chi2 scalars {c_s:.1f} on {m_s} (p {p_s:.2g}), profile {c_p:.1f} on {m_p}"
              + (f"; largest |z| {worst} {z[worst]:+.1f}" if worst else ""))
        print(f"report: {report}")
    return 0


def _cmd_paper_compare(args: argparse.Namespace) -> int:
    from ricecal.paper.archive import archived
    from ricecal.paper.compare import NOT_RUN, paper_compare

    out = paper_compare(args.designs, args.out, archive=args.archive)
    runs = out["runs"].drop_duplicates("statepoint_hash")
    n_not = int((runs["status"] == NOT_RUN).sum())
    n_arch = int(archived(runs["result_source"]).sum())
    print(f"{len(runs) - n_not} of {len(runs)} runs have a result" + (f" ({n_arch} from the archive)" if n_arch else "")
          + (f"; {n_not} not run (shown as such)" if n_not else ""))
    for statement in out["trend"]["statement"]:
        print(statement)
    for what, path in out["files"].items():
        print(f"{what}: {path}")
    return 0


def _cmd_stability(args: argparse.Namespace) -> int:
    from ricecal.measure.dumpio import read_dump
    from ricecal.sim.stability import GROWTH_TOL, cluster_stability, least_stable, load_run

    clump, factors, t_r = load_run(args.run_dir)
    particles = read_dump(args.dump)
    if args.mol is None:  # every whole clump: the least stable first, then that one in detail
        table = least_stable(particles, clump, factors, t_r, tangential=not args.sliding, progress=args.progress)
        if table.empty:
            raise InputError(f"stability: {args.dump} holds no whole clump of {clump.n_spheres} spheres")
        print(f"{len(table)} whole clumps; the least stable (critical dt_fraction, clumps moving, contacts):")
        for r in table.head(5).itertuples():
            print(f"  clump {r.mol}: {r.critical_dt_fraction:.3f} ({r.n_bodies}, {r.n_contacts})")
        core = [int(table["mol"].iloc[0])]
    else:
        try:
            core = [int(m) for m in args.mol.split(",")]
        except ValueError:
            raise InputError(f"stability: --mol {args.mol!r} is not a comma-separated list of clump ids (mol)") \
                from None
    cs = cluster_stability(particles, core, clump, factors, t_r, tangential=not args.sliding)
    plate = int((cs.contacts["kind"] == "plate").sum()) if len(cs.contacts) else 0
    print(f"step {cs.step}: clumps {', '.join(map(str, cs.bodies))} move ({len(cs.contacts)} contacts, {plate} with the "
          f"plate); Rayleigh time {t_r:.4g} s")
    for frac in args.dt_fraction:
        g = cs.growth(frac)
        print(f"dt_fraction {frac:g}: growth per step {g:.3f} ({'unstable' if g > 1 + GROWTH_TOL else 'stable'})")
    crit = cs.critical_dt_fraction()
    print(f"critical dt_fraction {crit:.3f}")
    modes = cs.mode_shares(max(args.dt_fraction))
    top = modes.loc[(modes["translation"] + modes["rotation"]).idxmax()]
    print(f"fastest mode at dt_fraction {max(args.dt_fraction):g}: clump {int(top['mol'])} "
          f"({top['rotation']:.0%} of the mode in its rotation, {top['translation']:.0%} in its translation), "
          f"eigenvalue {top['eigenvalue_real']:+.3f}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``ricecal`` command."""
    p = argparse.ArgumentParser(prog="ricecal", description="Calibrate DEM parameters of grain from "
                                "angle-of-repose tests with LIGGGHTS.")
    p.add_argument("--version", action="version", version=f"ricecal {__version__}")
    p.add_argument("--debug", action="store_true", help="show tracebacks and debug logging")
    p.add_argument("-v", "--verbose", action="store_true", help="log progress (INFO)")
    p.add_argument("-q", "--quiet", action="store_true", help="only errors")
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="run the state points (or the campaign) of a design YAML")
    r.add_argument("design", help="design YAML file")
    r.add_argument("--workers", "-j", type=int, default=None, help="parallel runs (default: site setting, all cores)")
    r.add_argument("--dry-run", action="store_true", help="render the decks, run nothing")
    r.add_argument("--timeout", type=float, default=None, help=TIMEOUT_HELP)
    r.add_argument("--retry-failed", action="store_true", help="rerun runs recorded as failed or timeout")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.set_defaults(func=_cmd_run)

    a = sub.add_parser("analyze", help="analyse a design table (Plackett-Burman or CCD) with statsmodels")
    a.add_argument("table", help="CSV with factor columns X1..X9 (or factor names) and a response column")
    a.add_argument("--design", choices=["pb", "ccd"], required=True)
    a.add_argument("--response", required=True, help="response column, e.g. HWR")
    a.add_argument("--json", action="store_true", help="print JSON instead of tables")
    a.set_defaults(func=_cmd_analyze)

    m = sub.add_parser("measure", help="angle of repose from photographs or a recording folder")
    m.add_argument("paths", nargs="+", help="photos, or one recording folder holding recording.yaml")
    m.add_argument("--mm-per-px", type=float, default=None, help="image scale in the plane of the pile axis")
    m.add_argument("--json", action="store_true")
    m.add_argument("--out", default=None, help="folder for annotated images (default: next to the photos)")
    m.set_defaults(func=_cmd_measure)

    s = sub.add_parser("synth", help="write a recording (photos, balance CSVs, recording.yaml) from a truth "
                       "design whose physics it does not state")
    s.add_argument("truth", metavar="TRUTH.yaml", help="design YAML (one set of factors; each seed is a repeat), "
                   "optionally with a synth: section")
    s.add_argument("out_dir", metavar="OUT_DIR", help="folder for the recording (new, empty or an earlier synth output)")
    s.add_argument("--workers", "-j", type=int, default=None, help="parallel truth runs (default: site setting)")
    s.add_argument("--timeout", type=float, default=None, help=TIMEOUT_HELP)
    s.add_argument("--no-progress", action="store_true", help="no progress bar")
    s.set_defaults(func=_cmd_synth)

    g = sub.add_parser("diagnose", help="calibrate the base model to a recording, locate the residuals, rank "
                       "candidate physics, refit with the one that explains them")
    g.add_argument("recording", metavar="RECORDING_DIR", help="recording folder holding recording.yaml")
    g.add_argument("--design", required=True, metavar="DESIGN.yaml",
                   help="design YAML: physics, seeds, output and an optional diagnose: section")
    g.add_argument("--out", default=None, help="report folder (default: <design output>/diagnose-<recording>)")
    g.add_argument("--check", action="append", default=[], metavar="RECORDING_DIR",
                   help="a recording of the same rice at another fill mass or rig, never fitted: the base and "
                        "recalibrated models are predicted on it (repeatable)")
    g.add_argument("--probe-all", action="store_true",
                   help="probe every candidate even when the base model fits (diagnose.attribute_always: true), "
                        "for the report's table of what the rig can see")
    g.add_argument("--workers", "-j", type=int, default=None, help="parallel runs (default: site setting)")
    g.add_argument("--timeout", type=float, default=None, help=TIMEOUT_HELP)
    g.add_argument("--no-progress", action="store_true", help="no progress bar")
    g.set_defaults(func=_cmd_diagnose)

    pr = sub.add_parser("predict", help="simulate a design at a recording's rig and compare every observable "
                        "with it; nothing fitted")
    pr.add_argument("recordings", nargs="+", metavar="RECORDING_DIR", help="recording folder(s) holding recording.yaml")
    pr.add_argument("--design", required=True, metavar="DESIGN.yaml",
                    help="design YAML: physics and seeds (its diagnose: section's via, views and instrument say how "
                         "simulated piles are measured)")
    pr.add_argument("--out", default=None,
                    help="report folder; one subfolder a recording (default: <design output>/predict-<recording>)")
    pr.add_argument("--workers", "-j", type=int, default=None, help="parallel runs (default: site setting)")
    pr.add_argument("--timeout", type=float, default=None, help=TIMEOUT_HELP)
    pr.add_argument("--no-progress", action="store_true", help="no progress bar")
    pr.set_defaults(func=_cmd_predict)

    c = sub.add_parser("paper-compare", help="ricecal's AOR against the paper's EDEM AOR (Table 6, verification) "
                       "for the runs of campaign files; runs nothing")
    c.add_argument("designs", nargs="+", metavar="CAMPAIGN.yaml", help="design files, e.g. campaigns/paper/*.yaml")
    c.add_argument("--out", default="docs/paper-comparison",
                   help="folder for table.csv, runs.csv, table.md and aor-table6.png (default: docs/paper-comparison)")
    c.add_argument("--archive", metavar="RUNS.csv", default=None,
                   help="runs.csv of earlier runs (e.g. docs/paper-comparison/runs.csv): its records stand in for the "
                        "state points the run store has no result for, matched by campaign name, variant, seed "
                        "and factors; the store's own results always win")
    c.set_defaults(func=_cmd_paper_compare)

    i = sub.add_parser("init", help="copy the example designs into a folder of your own (DIR/campaigns/)")
    i.add_argument("dir", metavar="DIR", help="a new or empty folder; the designs' runs go to DIR/runs/")
    i.add_argument("--force", action="store_true", help="overwrite example files that exist already")
    i.set_defaults(func=_cmd_init)

    f = sub.add_parser("reference", help="write the design-key reference and its JSON Schema from the validators")
    f.add_argument("--out", default="docs", help="folder for reference.md and design.schema.json (default: docs)")
    f.set_defaults(func=_cmd_reference)

    b = sub.add_parser("bench", help="ricecal's deck against a naive deck, then 1 against 2 workers, side by side "
                       "(wall time, sphere-steps/s, pipeline overhead, AOR)")
    b.add_argument("design", metavar="DESIGN.yaml", help="a one-run design, e.g. campaigns/bench.yaml")
    b.add_argument("--out", default=None, help="folder for the bench runs (default: a temporary folder)")
    b.set_defaults(func=_cmd_bench)

    ba = sub.add_parser("bench-adaptive", help="the adaptive search with and without running a point again, on a "
                        "DWR-like response with seed scatter above the tolerance (no LIGGGHTS; 6-10 s a search)")
    ba.add_argument("--realisations", type=int, default=40, help="paired noise realisations (default 40)")
    ba.add_argument("--noise-sd", type=float, default=1.6, help="one run's seed scatter, deg (default 1.6)")
    ba.add_argument("--budget", type=int, default=15, help="simulations per search, 5 verification runs included "
                    "(default 15, the DWR campaign's)")
    ba.add_argument("--scatter", choices=("gaussian", "student-t", "residuals"), default="gaussian",
                    help="shape of one run's scatter, scaled to --noise-sd: gaussian (default), student-t (3 dof, a "
                    "heavy tail) or residuals (seed-to-seed residuals of a campaign's runs, resampled)")
    ba.add_argument("--residuals", default=None, metavar="RUNS.csv",
                    help="with --scatter residuals: the campaign's runs.csv, e.g. docs/calibration/dwr/runs.csv")
    ba.add_argument("--out", default=None, metavar="CSV", help="write one row per search here")
    ba.add_argument("--no-progress", action="store_true", help="no progress bar")
    ba.set_defaults(func=_cmd_bench_adaptive)

    br = sub.add_parser("bench-refine", help="how often the chain's verification meets 3 %%, and after its refinement, "
                        "on an HWR-like response with seed scatter (no LIGGGHTS; ~0.1 s a campaign)")
    br.add_argument("--realisations", type=int, default=300, help="noise realisations per bump (default 300)")
    br.add_argument("--noise-sd", type=float, default=1.6, help="one run's seed scatter, deg (default 1.6)")
    br.add_argument("--refine", type=int, default=2, help="refinement rounds allowed (default 2, campaigns/hwr.yaml's)")
    br.add_argument("--replicates", type=int, default=5, help="verification seeds a round (default 5)")
    br.add_argument("--bump", type=float, nargs="+", default=[0.0, 1.5], metavar="DEG",
                    help="local rise at the answer the quadratic only partly sees, deg (default 0 1.5)")
    br.add_argument("--out", default=None, metavar="CSV", help="write one row per campaign here")
    br.add_argument("--no-progress", action="store_true", help="no progress bar")
    br.set_defaults(func=_cmd_bench_refine)

    bf = sub.add_parser("bench-futility", help="a verification that adds seeds, with and without stopping when those "
                        "left are unlikely to settle it: runs spent and verdicts lost (no LIGGGHTS; ~1 min)")
    bf.add_argument("--true-error", type=float, nargs="+", default=[-4.0, -3.5, -2.5, -2.0, -1.0, 0.0],
                    metavar="PCT", help="the verified point's true error, %% of the target (default -4 -3.5 -2.5 -2 -1 0)")
    bf.add_argument("--noise-sd", type=float, default=1.04,
                    help="one run's seed scatter, deg (default 1.04, the DWR multi-view verification's)")
    bf.add_argument("--replicates", type=int, default=5, help="seeds before any is added (default 5)")
    bf.add_argument("--max-replicates", type=int, default=15, help="seeds a round may grow to (default 15)")
    bf.add_argument("--futility", type=float, nargs="+", default=[0.0, 0.05], metavar="P",
                    help="the rules compared, campaign.verification.futility (default 0 0.05; the first is the base)")
    bf.add_argument("--realisations", type=int, default=2000, help="rounds per true error (default 2000)")
    bf.add_argument("--target", type=float, default=33.46, help="the physical AOR, deg (default 33.46, DWR)")
    bf.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    bf.add_argument("--out", default=None, metavar="CSV", help="write the summary (one row per true error and rule) here")
    bf.set_defaults(func=_cmd_bench_futility)

    bc = sub.add_parser("bench-centre", help="how often the CCD's box holds the target on a scattered path, with the "
                        "paper's least-error centre and the monotone fit's (no LIGGGHTS; a few seconds)")
    bc.add_argument("--realisations", type=int, default=2000, help="paths per case (default 2000)")
    bc.add_argument("--steps", type=int, default=6, help="path points (default 6, the paper's)")
    bc.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    bc.add_argument("--out", default=None, metavar="CSV", help="write the table (one row per case and rule) here")
    bc.set_defaults(func=_cmd_bench_centre)

    e = sub.add_parser("export", help="the calibrated material as a LIGGGHTS include file, its clump file and a JSON")
    e.add_argument("design", metavar="DESIGN.yaml", help="the design (its factors), or a campaign with --from-campaign")
    e.add_argument("--from-campaign", nargs="?", const=True, default=False, metavar="RECORDS",
                   help="take the factors of the finished campaign's verification: from the run store "
                        "(<output>/<campaign.folder>/verification.json), or from a records folder holding its "
                        "verification.json (e.g. docs/calibration/dwr)")
    e.add_argument("--out", default="material", help="folder for the files (default: ./material)")
    e.set_defaults(func=_cmd_export)

    rm = sub.add_parser("remeasure", help="measure finished runs again from their kept piles (pile.npz) with "
                        "today's instrument (front view, azimuthal profile, multi-view AOR), without LIGGGHTS; "
                        "rewrites their result.json")
    rm.add_argument("target", metavar="DESIGN.yaml|RECORDS", help="a design (its run store) or a records folder, "
                    "e.g. docs/calibration/hwr/runs")
    rm.add_argument("--views", type=int, default=None, help="camera azimuths of the multi-view AOR over 180 deg "
                    "(default: the design's post.views, 12)")
    rm.add_argument("--window", type=float, nargs=2, default=None, metavar=("LO", "HI"),
                    help="flank-fit window as fractions of the pile height (default: the design's, or each run's own)")
    rm.add_argument("--no-progress", action="store_true", help="no progress bar")
    rm.set_defaults(func=_cmd_remeasure)

    cp = sub.add_parser("compare-responses", help="the front view, the multi-view AOR and the azimuthal profile "
                        "side by side on a campaign's records: seed scatter, the CCD on each, runs for a 3 %% interval "
                        "(runs nothing)")
    cp.add_argument("design", metavar="DESIGN.yaml", help="the campaign file, e.g. campaigns/dwr.yaml")
    cp.add_argument("records", metavar="RECORDS", help="its run records, e.g. docs/calibration/dwr/runs")
    cp.add_argument("--out", default=None, metavar="DIR", help="write the tables and comparison.md here")
    cp.set_defaults(func=_cmd_compare_responses)

    sm = sub.add_parser("second-measurement", help="what a balance under the plate or the pile's height adds to "
                        "the AOR: each calibrated factor's interval with each set of targets, from a campaign's "
                        "committed CCD (runs nothing)")
    sm.add_argument("records", metavar="RECORDS", nargs="+",
                    help="campaign records folders, e.g. docs/calibration/hwr docs/calibration/dwr")
    sm.add_argument("--update", default=None, metavar="FILE.md",
                    help="put the tables between the second-measurement markers of this file instead of printing them")
    sm.set_defaults(func=_cmd_second_measurement)

    bv = sub.add_parser("beverloo", help="the calibrated 40 g discharge rate of each rice beside the Beverloo "
                        "correlation with published constants (low, central, high), from the committed records "
                        "(runs nothing)")
    bv.add_argument("records", metavar="RECORDS_DIR", nargs="+",
                    help="rices' records folders, e.g. docs/calibration/hwr docs/calibration/dwr")
    bv.add_argument("--update", default=None, metavar="FILE.md",
                    help="put the tables between the beverloo markers of this file instead of printing them")
    bv.set_defaults(func=_cmd_beverloo)

    ar = sub.add_parser("archive", help="copy statepoint.json and result.json of every finished run of a design's "
                        "store into a folder (a few kB a run: commit it as a long campaign goes)")
    ar.add_argument("design", metavar="DESIGN.yaml")
    ar.add_argument("dest", metavar="DEST", help="e.g. docs/calibration/hwr/runs")
    ar.set_defaults(func=_cmd_archive)

    rs = sub.add_parser("restore", help="put archived runs back into a design's run store, so that ricecal run "
                        "skips them (each checked against its hash)")
    rs.add_argument("src", metavar="ARCHIVE")
    rs.add_argument("design", metavar="DESIGN.yaml")
    rs.set_defaults(func=_cmd_restore)

    rp = sub.add_parser("report", help="a campaign's report and tables from the runs already in its store "
                        "(runs nothing; stops at the first stage with a run missing)")
    rp.add_argument("design", metavar="DESIGN.yaml")
    rp.add_argument("--out", default=None, help="folder for the report and tables (default: <output>/<campaign.folder>, campaign by default)")
    rp.add_argument("--truth", metavar="TRUTH.yaml", default=None,
                    help="a proof case: the truth design a recording was synthesised from (ricecal synth); its "
                         "factors are set beside the calibrated answer, the joint region and the AOR alone's answer")
    rp.set_defaults(func=_cmd_report)

    st = sub.add_parser("status", help="where a design's runs stand: done, running (how far), waiting; for a "
                        "campaign its stage, the runs still to come and their core-hours (runs nothing)")
    st.add_argument("design", metavar="DESIGN.yaml", help="a design or a campaign, e.g. campaigns/hwr.yaml")
    st.add_argument("--workers", "-j", type=int, default=None,
                    help="runs at once, for the wall-time estimate (default: the site setting)")
    st.add_argument("--dt", type=float, nargs="+", default=None, metavar="FRACTION",
                    help="count the runs of a time-step study at these steps (ricecal dt-study), e.g. --dt 0.125 "
                         "0.25 0.32 0.5")
    st.set_defaults(func=_cmd_status)

    bf = sub.add_parser("bench-full", help="one full-scale run per design: the default deck against the fast one "
                        "(dt auto, shared fill) side by side, then on MPI ranks; wall and simulated time per stage, "
                        "sphere-steps/s, AOR, pile height, discharge rate")
    bf.add_argument("designs", nargs="+", metavar="DESIGN.yaml", help="e.g. campaigns/speed/full-hwr.yaml")
    bf.add_argument("--ranks", type=int, default=2, help="MPI ranks of the last column (default 2; 1: none)")
    bf.set_defaults(func=_cmd_bench_full)

    sc = sub.add_parser("speed-check", help="each speed option (and MPI ranks) against the default deck on a "
                        "design's seeds: do the azimuthal AOR, pile height and discharge rate stay within scatter?")
    sc.add_argument("design", metavar="DESIGN.yaml", help="e.g. campaigns/speed/mid.yaml (three seeds)")
    sc.add_argument("--ranks", type=int, default=2, help="MPI ranks of the last check (default 2; 1: none)")
    sc.add_argument("--workers", "-j", type=int, default=None, help="serial runs at once (default: site setting)")
    sc.add_argument("--options", nargs="+", default=None, metavar="OPTION",
                    help="the options to check, the default deck first (default: all: 'default' 'dt auto' "
                         "'reuse fill' 'fast')")
    sc.set_defaults(func=_cmd_speed_check)

    dt = sub.add_parser("dt-study", help="a design's seeds at several time steps: is the pile and the discharge "
                        "converged in the step?")
    dt.add_argument("design", metavar="DESIGN.yaml", help="e.g. campaigns/timestep/hwr-16g.yaml (five seeds)")
    dt.add_argument("--dt", type=float, nargs="+", default=[0.125, 0.25, 0.32, 0.5], metavar="FRACTION",
                    help="time steps, fractions of the Rayleigh time (default 0.125 0.25 0.32 0.5; the finest "
                         "is the reference)")
    dt.add_argument("--workers", "-j", type=int, default=None, help="runs at once (default: site setting)")
    dt.add_argument("--timeout", type=float, default=None, help=TIMEOUT_HELP)
    dt.add_argument("--out", default=None, metavar="DIR", help="tables and figure (default <output>/dt-study)")
    dt.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    dt.add_argument("--stored-only", action="store_true",
                    help="run nothing: tabulate the runs the design's store holds (a study part way)")
    dt.set_defaults(func=_cmd_dt_study)

    x = sub.add_parser("diagnose-index", help="the index of diagnosed proof cases (docs/diagnose/README.md)")
    x.add_argument("docs_dir", metavar="DOCS_DIR", help="folder holding one report folder per case")
    x.add_argument("truth_dir", metavar="TRUTH_DIR", help="folder of the cases' truth-<case>.yaml")
    x.add_argument("cases", nargs="+", metavar="CASE")
    x.set_defaults(func=_cmd_diagnose_index)

    cr = sub.add_parser("calibrated-readme", help="the README's 'Calibrated parameters' section from the "
                        "committed campaign records of both rices")
    cr.add_argument("readme", metavar="README", help="the README with the section's markers")
    cr.add_argument("--records", default="docs/calibration", metavar="DIR",
                    help="folder holding hwr/ and dwr/ (make calibration-records; default docs/calibration)")
    cr.set_defaults(func=_cmd_calibrated_readme)

    t = sub.add_parser("stability", help="growth per time step of the linearised contacts around chosen clumps "
                       "of a dump (why a run blew up; ricecal.sim.stability)")
    t.add_argument("run_dir", metavar="RUN_DIR", help="the run's directory (statepoint.json, clump.txt, result.json)")
    t.add_argument("dump", metavar="DUMP", help="a dump custom snapshot with id mol x y z radius")
    t.add_argument("--mol", help="comma-separated clump ids (mol) to analyse (default: every whole clump, "
                   "the least stable reported)")
    t.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    t.add_argument("--dt-fraction", type=float, nargs="+", default=[0.25, 0.35, 0.5],
                   help="time steps to test, in Rayleigh times (default: 0.25 0.35 0.5)")
    t.add_argument("--sliding", action="store_true", help="every tangential contact sliding (no tangential spring)")
    t.set_defaults(func=_cmd_stability)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``ricecal`` console script; returns the exit code."""
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv:  # a bare `ricecal`: the overview a newcomer is after, not a usage error
        parser.print_help()
        return 0
    args = parser.parse_args(argv)
    level = logging.DEBUG if args.debug else logging.INFO if args.verbose else \
        logging.ERROR if args.quiet else logging.WARNING
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr)
    try:
        return int(args.func(args) or 0)
    except RicecalError as err:
        if args.debug:
            raise
        print(f"ricecal: {' '.join(str(err).split())}", file=sys.stderr)
        return err.exit_code
    except KeyboardInterrupt:
        print("ricecal: interrupted; rerun the same command to continue where it stopped", file=sys.stderr)
        return 130
    except (OSError, ValueError) as err:
        if args.debug:
            raise
        print(f"ricecal: {type(err).__name__}: {' '.join(str(err).split())}", file=sys.stderr)
        return InputError.exit_code if isinstance(err, (FileNotFoundError, ValueError)) else 1


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
