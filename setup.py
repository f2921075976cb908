"""Build hook: the checkout's ``scenarios/`` and ``docs/`` go into the wheel as package data.

Everything else is in ``pyproject.toml``. ``scenarios/`` stays where it is in the checkout (so
``python -m sumo_ridepool scenarios/manhattan.sumocfg`` works there, and a new file in it is
picked up without listing it); a built wheel carries a copy of every file of it as
``sumo_ridepool/scenarios/`` and of ``docs/*.md`` as ``sumo_ridepool/docs/``
(``sumo_ridepool.catalog`` finds either).
"""

from __future__ import annotations

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent
#: checkout folder -> (folder inside the package, file patterns)
SHIPPED = {"scenarios": ("scenarios", ("*",)), "docs": ("docs", ("*.md",))}


class BuildPyWithData(build_py):
    """``build_py`` that also copies :data:`SHIPPED` into the package of the build."""

    def run(self) -> None:
        super().run()
        if self.editable_mode:  # an editable install reads the checkout's folders
            return
        for src_name, (dest_name, patterns) in SHIPPED.items():
            src = HERE / src_name
            dest = Path(self.build_lib) / "sumo_ridepool" / dest_name
            if not src.is_dir():
                continue
            dest.mkdir(parents=True, exist_ok=True)
            for pattern in patterns:
                for f in sorted(src.glob(pattern)):
                    if f.is_file() and not f.name.startswith("."):
                        shutil.copy2(f, dest / f.name)


setup(cmdclass={"build_py": BuildPyWithData})
