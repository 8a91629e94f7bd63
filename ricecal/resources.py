"""Files ricecal ships beside its code: the LIGGGHTS deck templates, the default rig's meshes, example designs.

In a checkout they are the top-level folders ``templates/``, ``meshes/`` and ``campaigns/``, where
users read and edit them. An installed wheel carries copies of the same folders inside the package
(``ricecal/_shipped/<name>``), which the build puts there (``setup.py``), so that ``ricecal`` finds
them from any working directory. The copies are byte-identical, so a run's identity (which
fingerprints the template's bytes) is the same from a wheel and from a checkout.
"""

from __future__ import annotations

import logging
import shutil
from importlib import resources
from pathlib import Path

from ricecal.errors import InputError

log = logging.getLogger(__name__)

#: The folders shipped with the package.
SHIPPED = ("templates", "meshes", "campaigns")
#: Where the build puts them inside the package.
SHIPPED_PACKAGE_DIR = "_shipped"
#: The example designs ``ricecal init`` copies (paths inside ``campaigns/``): every one uses the
#: project's safe defaults (tests/test_wheel.py). The other files of ``campaigns/`` are the designs
#: of committed measurements, kept as they ran (``campaigns/README.md``).
EXAMPLES = ("single-hwr.yaml", "single-dwr.yaml", "hwr.yaml", "dwr.yaml", "quick.yaml", "ci.yaml",
            "test-small.yaml", "bench.yaml")


def resource_dir(name: str) -> Path:
    """The folder of a shipped resource: the installed copy, else the checkout's top-level folder.

    Parameters
    ----------
    name : {"templates", "meshes", "campaigns"}
        Which folder.

    Returns
    -------
    pathlib.Path
        The folder. It is returned even if it does not exist (a broken install), so that the
        error names the path where the file was looked for.
    """
    if name not in SHIPPED:
        raise ValueError(f"unknown resource folder {name!r}; one of {', '.join(SHIPPED)}")
    installed = Path(str(resources.files("ricecal"))) / SHIPPED_PACKAGE_DIR / name
    if installed.is_dir():
        return installed
    return Path(__file__).resolve().parent.parent / name


def init_examples(dest: str | Path, *, force: bool = False) -> list[Path]:
    """Copy the example designs into ``dest/campaigns/`` (their runs then go to ``dest/runs/``).

    Parameters
    ----------
    dest : str or pathlib.Path
        A new or empty folder (or one holding an earlier ``ricecal init``, with ``force``).
    force : bool
        Overwrite example files that exist already.

    Returns
    -------
    list of pathlib.Path
        The files written.

    Raises
    ------
    InputError
        If an example file exists and ``force`` is not set, or the shipped designs are missing.
    """
    src = resource_dir("campaigns")
    dest = Path(dest)
    if dest.exists() and not dest.is_dir():
        raise InputError(f"{dest} exists and is not a folder; give a new or empty folder to `ricecal init`")
    written = []
    for rel in EXAMPLES:
        s, d = src / rel, dest / "campaigns" / rel
        if not s.is_file():
            raise InputError(f"example design {s} is missing from this installation; reinstall ricecal "
                             f"(pip install --force-reinstall ricecal)")
        if d.exists() and not force:
            raise InputError(f"{d} exists already; pass --force to overwrite the example designs")
        d.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(s, d)
        written.append(d)
    log.info("copied %d example designs to %s", len(written), dest / "campaigns")
    return written
