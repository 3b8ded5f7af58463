"""Build step that pyproject.toml cannot express: the wheel carries the programs and example
scenes the package uses (`vpasm._io.shipped`), copied from the project's top-level programs/
and examples/scenes/ into vpasm/_data with their relative layout, so there is one copy of each
in the source tree."""

from __future__ import annotations

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent
SHIPPED = {"programs": "*.vp", "examples/scenes": "*.toml"}


class BuildWithData(build_py):
    def run(self) -> None:
        super().run()
        for folder, pattern in SHIPPED.items():
            target = Path(self.build_lib) / "vpasm" / "_data" / folder
            target.mkdir(parents=True, exist_ok=True)
            for f in sorted((HERE / folder).glob(pattern)):
                shutil.copy2(f, target / f.name)


setup(cmdclass={"build_py": BuildWithData})
