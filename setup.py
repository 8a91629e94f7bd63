"""Build hook: ship the top-level templates/, meshes/ and campaigns/ inside the package.

Users read and edit those folders at the top of the checkout; an installed ricecal finds its
copies as package data (ricecal.resources). Everything else is in pyproject.toml.
"""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
SHIPPED = ("templates", "meshes", "campaigns")


class BuildPyWithShipped(build_py):
    """build_py that also copies the shipped folders into ``ricecal/_shipped/``."""

    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return  # an editable install reads the checkout's own folders
        for name in SHIPPED:
            dst = Path(self.build_lib) / "ricecal" / "_shipped" / name
            if dst.exists():
                shutil.rmtree(dst)
            shutil.copytree(ROOT / name, dst, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", ".*"))


setup(cmdclass={"build_py": BuildPyWithShipped})
