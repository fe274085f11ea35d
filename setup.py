"""Packaging: the wheel carries the stdlib and the C runtime inside the `mdlc`
package (as mdlc/stdlib and mdlc/runtime, where library.stdlib_dir() and
build.runtime_dir() look first), so an mdlc installed from a wheel builds and
runs models without this repository. Metadata is in pyproject.toml."""
import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
DATA = ("stdlib", "runtime")  # repository folders shipped inside the package
SKIP = shutil.ignore_patterns("*.o", "*.a", "build", "__pycache__")


class BuildWithData(build_py):
    def run(self):
        super().run()
        if self.editable_mode:  # an editable install finds them in the repository
            return
        for name in DATA:
            target = Path(self.build_lib) / "mdlc" / name
            shutil.rmtree(target, ignore_errors=True)
            shutil.copytree(ROOT / name, target, ignore=SKIP)


setup(cmdclass={"build_py": BuildWithData})
