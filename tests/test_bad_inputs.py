"""The bad-input corpus (tests/bad_inputs/expected.yaml) through the real CLI.

Each case runs ``ricecal`` in a subprocess on a fresh copy of the corpus whose ``out/``
already holds a finished small-rig run (seed 1 of the reference campaign) and a
results.csv. Asserted per case: the exit code (2 bad input, 3 failed run), exactly one
stderr line starting ``ricecal: ``, that it names the key or file, no traceback, no
process left behind, and that nothing already written changed:

* exit 2: no file that existed changes at all (bytes and mtime);
* exit 3: the same, except that the rig meshes in ``out/meshes`` may be rewritten with
  identical bytes (every ``ricecal run`` renders them, atomically) and ``out/results.csv``
  is regenerated, with the finished run's row unchanged.

New files may appear only under ``out/`` (e.g. the failed run's directory). The cases
run a few at a time in a module fixture; each case is then its own test.
"""

from __future__ import annotations

import hashlib
import importlib.util
import io
import math
import os
import shutil
import stat
import subprocess
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import pytest
import yaml

from smallrig import RICECAL, reference_campaign, wait_no_processes_in

# it runs the small rig once (the finished run every case starts with) and ~100 CLI calls: not 'fast'
pytestmark = pytest.mark.liggghts

CORPUS = Path(__file__).resolve().parent / "bad_inputs"
CASES = yaml.safe_load((CORPUS / "expected.yaml").read_text())
PARALLEL = 3


def _available(case: dict) -> bool:
    mod = case.get("requires")
    if not mod:
        return True
    try:
        return importlib.util.find_spec(mod) is not None
    except ModuleNotFoundError:
        return False


def _snapshot(root: Path) -> dict[str, tuple[int, str, int]]:
    """relative path -> (size, sha256, mtime_ns) of every file below ``root``."""
    snap = {}
    for p in sorted(root.rglob("*")):
        if p.is_file() and not p.is_symlink():
            st = p.stat()
            snap[p.relative_to(root).as_posix()] = (st.st_size, hashlib.sha256(p.read_bytes()).hexdigest(),
                                                    st.st_mtime_ns)
    return snap


@dataclass
class Outcome:
    case: dict
    here: Path
    proc: subprocess.CompletedProcess
    before: dict
    after: dict
    leftover: list[int]
    finished_hash: str | None
    results_before: str | None


def _prepare(here: Path, reference) -> tuple[str | None, str | None]:
    """Copy the corpus to ``here`` and put the finished seed-1 run into ``here/out``.

    Returns the finished run's hash and the results.csv text put there (None, None without).
    """
    shutil.copytree(CORPUS, here)
    for exe in (here / "engines").iterdir():  # git may not keep the modes: set them
        exe.chmod(0o644 if exe.name == "not_executable" else 0o755)
    if reference is None:
        return None, None
    out = here / "out"
    run = reference.run_dir(1)
    shutil.copytree(run, out / run.name)            # copy2: keeps the mtimes
    shutil.copytree(reference.out / "meshes", out / "meshes")
    text = reference.table[reference.table["seed"] == 1].to_csv(index=False)
    (out / "results.csv").write_text(text)
    return run.name, text


def _run_case(case: dict, here: Path, reference) -> Outcome:
    finished, results_before = _prepare(here, reference)
    before = _snapshot(here)
    file = here / case["file"]

    def sub(s: str) -> str:
        return str(s).replace("{here}", str(here)).replace("{file}", str(file))

    env = {k: v for k, v in os.environ.items() if not k.startswith("RICECAL_")}  # no site settings of this machine
    env.update({k: sub(v) for k, v in (case.get("env") or {}).items()})
    proc = subprocess.run([RICECAL, *[sub(a) for a in case["command"]]], capture_output=True, text=True,
                          timeout=300, cwd=here, env=env, stdin=subprocess.DEVNULL)
    leftover = wait_no_processes_in(here, timeout_s=5.0)
    return Outcome(case, here, proc, before, _snapshot(here), leftover, finished, results_before)


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory, request) -> dict[str, Outcome]:
    selected = {item.callspec.params["case"]["name"] for item in request.session.items
                if item.module is request.module and "case" in getattr(getattr(item, "callspec", None), "params", {})}
    reference = reference_campaign(tmp_path_factory.getbasetemp()) if shutil.which("liggghts") else None
    root = tmp_path_factory.mktemp("bad-inputs")
    todo = [c for c in CASES if c["name"] in selected and _available(c)
            and not (c.get("done_before") and reference is None)]
    with ThreadPoolExecutor(PARALLEL) as pool:
        futs = {c["name"]: pool.submit(_run_case, c, root / c["name"], reference) for c in todo}
        return {name: f.result() for name, f in futs.items()}


def test_corpus_is_big_and_consistent():
    names = [c["name"] for c in CASES]
    assert len(names) == len(set(names)) >= 30
    for c in CASES:
        assert (CORPUS / c["file"]).exists() or c["file"] == "engines", c
        assert c["exit"] in (2, 3) and c["expect"], c
        assert c["command"][0] in ("run", "analyze", "measure"), c
    assert not (CORPUS / "out").exists(), "a case wrote into the corpus itself"


@pytest.mark.parametrize("case", CASES, ids=[c["name"] for c in CASES])
def test_bad_input(case, outcomes, request):
    if not _available(case):
        pytest.skip(f"{case['requires']} is not importable here (TODO: enable once it lands)")
    if case.get("xfail"):
        request.applymarker(pytest.mark.xfail(reason=case["xfail"], strict=False))
    if case["name"] not in outcomes:
        pytest.skip("needs a finished small-rig run (LIGGGHTS not installed)")
    o = outcomes[case["name"]]
    err = o.proc.stderr
    detail = f"\n--- stdout\n{o.proc.stdout[-1500:]}\n--- stderr\n{err[-3000:]}"
    assert "Traceback" not in err, detail
    lines = [ln for ln in err.splitlines() if ln.startswith("ricecal: ")]
    assert len(lines) == 1, f"expected exactly one 'ricecal: ' line{detail}"
    assert case["expect"] in lines[0], f"{case['expect']!r} not in {lines[0]!r}"
    assert o.proc.returncode == case["exit"], detail
    assert not o.leftover, f"processes left working in the corpus copy: {o.leftover}"
    if case.get("done_before"):
        assert o.finished_hash and f"{o.finished_hash}  seed 1" in o.proc.stdout and "(done before)" in o.proc.stdout, \
            detail

    changed = []
    for rel, (size, digest, mtime) in o.before.items():
        now = o.after.get(rel)
        if now is None:
            changed.append(f"{rel}: deleted")
            continue
        relaxed = case["exit"] == 3 and (rel.startswith("out/meshes/") or rel == "out/results.csv")
        if rel == "out/results.csv" and relaxed and now[1] != digest:
            if not _same_row(pd.read_csv(io.StringIO(o.results_before)), pd.read_csv(o.here / rel), o.finished_hash):
                changed.append(f"{rel}: the finished run's row changed")
            continue
        if now[1] != digest:
            changed.append(f"{rel}: content changed")
        elif now[2] != mtime and not relaxed:
            changed.append(f"{rel}: rewritten (mtime changed)")
    assert not changed, "files already written changed:\n" + "\n".join(changed)
    stray = [rel for rel in set(o.after) - set(o.before) if not rel.startswith("out/")]
    assert not stray, f"files written outside out/: {sorted(stray)}"


def _same_row(old: pd.DataFrame, new: pd.DataFrame, sp_hash: str) -> bool:
    """The row of ``sp_hash`` holds the same values in both tables (NaN equal to NaN)."""
    a = old[old["statepoint_hash"] == sp_hash].iloc[0]
    b = new[new["statepoint_hash"] == sp_hash]
    if len(b) != 1:
        return False
    b = b.iloc[0]
    for col, va in a.items():
        vb = b.get(col)
        if isinstance(va, float) and math.isnan(va):
            if not (isinstance(vb, float) and math.isnan(vb)):
                return False
        elif va != vb:
            return False
    return True


def test_engines_are_executable_in_git():
    """The fake engines must keep their x bit when committed (the test sets it anyway)."""
    for exe in (CORPUS / "engines").iterdir():
        want = exe.name != "not_executable"
        assert bool(exe.stat().st_mode & stat.S_IXUSR) == want, exe
