"""Build hook: record the git commit in the built package (``ditsmc/_build_info.py``).

Everything else is in pyproject.toml.  A non-editable install (``pip install .``) copies the
package out of the checkout, so the report could no longer ask git where it came from; the
commit is written into the wheel instead (and into an sdist, for a wheel built from it later).
An editable install asks git at run time and gets no file.
"""

import importlib.util
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py
from setuptools.command.sdist import sdist

ROOT = Path(__file__).resolve().parent
PACKAGE = ROOT / "src" / "ditsmc"


def _revision_module():
    # Loaded by path: importing the package would need its dependencies at build time.
    spec = importlib.util.spec_from_file_location("_ditsmc_revision", PACKAGE / "_revision.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _write_build_info(package_dir: Path) -> None:
    rev = _revision_module()
    revision = rev.from_git(PACKAGE / "_revision.py")
    target = package_dir / "_build_info.py"
    if revision is None and target.exists():
        return  # built from an sdist, which already carries the commit it was made from
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(rev.build_info_source(revision or rev.NOT_A_CHECKOUT), encoding="utf-8")


class BuildPyWithRevision(build_py):
    def run(self):
        super().run()
        if not getattr(self, "editable_mode", False):
            _write_build_info(Path(self.build_lib) / "ditsmc")

    def get_outputs(self, include_bytecode=True):
        outputs = super().get_outputs(include_bytecode)
        info = str(Path(self.build_lib) / "ditsmc" / "_build_info.py")
        if not getattr(self, "editable_mode", False) and info not in outputs:
            outputs.append(info)
        return outputs


class SdistWithRevision(sdist):
    def make_release_tree(self, base_dir, files):
        super().make_release_tree(base_dir, files)
        _write_build_info(Path(base_dir) / "src" / "ditsmc")


setup(cmdclass={"build_py": BuildPyWithRevision, "sdist": SdistWithRevision})
