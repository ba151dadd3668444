"""The commit this package came from, asked of git.

Standard library only, and importing nothing of ditsmc: ``setup.py`` loads this file by path at
build time (when NumPy and the rest may not be installed) to write ``ditsmc/_build_info.py``
into a built package, and :func:`ditsmc.study.git_revision` uses it at run time in a source
checkout (editable install, ``PYTHONPATH``).
"""

from __future__ import annotations

import subprocess
from pathlib import Path

NOT_A_CHECKOUT = "not a git checkout"


def from_git(path: str | Path | None = None) -> str | None:
    """``"git <short sha>"`` (plus ``" with local changes"`` when tracked files differ from the
    commit) of the repository that tracks ``path`` (default: this file), or None.

    None also when git is missing or ``path`` is not tracked by the repository git finds: a copy
    of the package inside some other repository (a virtualenv in a project, say) must not report
    that repository's commit.
    """
    path = Path(__file__ if path is None else path).resolve()

    def git(*args: str) -> str:
        return subprocess.run(["git", "-C", str(path.parent), *args], capture_output=True, text=True,
                              timeout=10, check=True).stdout.strip()

    try:
        git("ls-files", "--error-unmatch", "--", path.name)
        rev = git("rev-parse", "--short", "HEAD")
        dirty = git("status", "--porcelain", "--untracked-files=no")
    except (OSError, subprocess.SubprocessError):
        return None
    return f"git {rev}{' with local changes' if dirty else ''}"


def build_info_source(revision: str) -> str:
    """The text of ``_build_info.py`` recording ``revision``."""
    return ('"""Written when this copy of ditsmc was built (``setup.py``): the commit it came from."""\n\n'
            f"GIT_REVISION = {revision!r}\n")
