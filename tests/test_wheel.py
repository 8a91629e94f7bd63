"""A real wheel, installed into a fresh virtual environment, works from any folder.

The wheel is built from a copy of the checkout (``pip wheel``), installed without the checkout
on the path, and asked to render a design that lives outside the repository
(``ricecal run --dry-run``) and to copy its example designs (``ricecal init``). The third-party
libraries are taken from this interpreter's site-packages through a plain path entry, so that
nothing is downloaded and the checkout's own editable install (a finder that a ``.pth`` file
would start) is not seen.
"""

from __future__ import annotations

import json
import os
import shutil
import site
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest
import yaml

from conftest import CAMPAIGNS, ROOT
from ricecal.resources import EXAMPLES

SKIP = shutil.ignore_patterns("runs", "build", "dist", "*.egg-info", "__pycache__", ".pytest_cache", ".git", "_shipped")


@pytest.fixture(scope="module")
def venv(tmp_path_factory):
    """A virtual environment with the built wheel installed (no dependencies fetched)."""
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    shutil.copytree(ROOT, src, ignore=SKIP)
    dist = tmp / "dist"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(dist), str(src)],
                   check=True, capture_output=True, text=True)
    wheel = next(dist.glob("ricecal-*.whl"))
    env_dir = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(env_dir)], check=True)
    purelib = Path(sysconfig.get_path("purelib", vars={"base": str(env_dir), "platbase": str(env_dir)}))
    # the wheel itself, unpacked as pip would (a wheel is a zip of the install tree)
    with zipfile.ZipFile(wheel) as zf:
        zf.extractall(purelib)
    # this interpreter's libraries, as a path entry: its .pth files (the editable finder) are not run
    (purelib / "_host_libs.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    return {"python": str(env_dir / "bin" / "python"), "wheel": wheel, "purelib": purelib}


def _ricecal(venv, *args, cwd):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "RICECAL_SITE")}
    env["HOME"] = str(cwd)  # no site.yaml of this machine's user
    return subprocess.run([venv["python"], "-m", "ricecal", *args], cwd=cwd, env=env, capture_output=True, text=True)


def test_wheel_ships_templates_meshes_and_designs(venv):
    names = zipfile.ZipFile(venv["wheel"]).namelist()
    for f in ("ricecal/_shipped/templates/aor_funnel.lmp.j2", "ricecal/_shipped/campaigns/single-hwr.yaml",
              "ricecal/data/paper_table6.csv", "ricecal/sim/deck.py"):
        assert f in names, f
    assert not [n for n in names if n.startswith("ricecal/") and n.count("/") == 1
                and n.split("/")[1] in ("config.py", "deck.py", "post.py")], "stale flat modules in the wheel"
    shipped = {n.split("_shipped/templates/")[1] for n in names if "_shipped/templates/" in n}
    assert shipped == {p.name for p in (ROOT / "templates").iterdir()}


def test_installed_ricecal_renders_a_design_outside_the_repository(venv, tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    where = subprocess.run([venv["python"], "-c", "import ricecal, sys; print(ricecal.__file__)"],
                           cwd=tmp_path, capture_output=True, text=True, check=True, env=env).stdout.strip()
    assert where.startswith(str(venv["purelib"])), where      # the wheel, not the checkout
    design = yaml.safe_load((CAMPAIGNS / "test-small.yaml").read_text())
    design["output"] = "runs"
    (tmp_path / "mine.yaml").write_text(yaml.safe_dump(design))
    out = _ricecal(venv, "run", "mine.yaml", "--dry-run", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    decks = list((tmp_path / "runs").glob("*/in.deck"))
    assert len(decks) == len(design["seeds"])
    # the same state point hashes as from the checkout: the shipped template is the same bytes
    from ricecal.model.design import load_design
    from ricecal.sim.statepoint import statepoints
    from ricecal.sim.deck import prepare

    here = {prepare(sp, tmp_path / "m").hash for sp in statepoints(load_design(tmp_path / "mine.yaml"))}
    assert {d.parent.name for d in decks} == here
    sp = json.loads((decks[0].parent / "statepoint.json").read_text())
    assert sp


def test_installed_ricecal_init_copies_examples_that_render(venv, tmp_path):
    out = _ricecal(venv, "init", "work", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    single = tmp_path / "work" / "campaigns" / "single-hwr.yaml"
    assert single.is_file() and (tmp_path / "work" / "campaigns" / "hwr.yaml").is_file()
    again = _ricecal(venv, "init", "work", cwd=tmp_path)
    assert again.returncode == 2 and "--force" in again.stderr
    dry = _ricecal(venv, "run", str(single), "--dry-run", cwd=tmp_path)
    assert dry.returncode == 0, dry.stderr
    assert "warn" not in dry.stderr.lower(), dry.stderr          # the shipped design runs clean
    assert list((tmp_path / "work" / "runs" / "single-hwr").glob("*/in.deck"))


@pytest.mark.parametrize("name", EXAMPLES)
def test_example_designs_use_the_safe_defaults(name):
    """Every design ``ricecal init`` hands a new user loads without a time-step warning."""
    from ricecal.calibrate.timestep import time_step_warning
    from ricecal.model.design import load_design

    assert time_step_warning(load_design(CAMPAIGNS / name)) is None
