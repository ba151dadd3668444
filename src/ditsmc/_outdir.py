"""An output directory that holds one run, whole.

:func:`check` says, before anything is computed, whether a directory can be (re)placed by a run's
output; :func:`staged` gives a temporary sibling to write into and, when the block finishes,
swaps it in for the directory in one step.  A rerun, finished or interrupted, leaves either the
previous complete output or the new complete one, never a mix: on Linux the swap is one
``renameat2(RENAME_EXCHANGE)``; elsewhere two renames, with the old directory moved back if the
second fails.  A sibling left behind by a killed process is removed by the next run into the
same directory.

Standard library only.
"""

from __future__ import annotations

import ctypes
import errno
import glob
import os
import shutil
import sys
import tempfile
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path

__all__ = ["PARTIAL_SUFFIX", "STORES", "OutputDirError", "check", "staged"]

_SUFFIX = ".partial"
#: The suffix of a staged sibling; a sibling named ``.<out name>.<pid>.*<suffix>`` whose process no
#: longer runs is removed by the next :func:`staged` of the same directory.
PARTIAL_SUFFIX = _SUFFIX


class OutputDirError(ValueError):
    """An output directory :func:`check` refuses: a ValueError of its own, so that a caller that
    checks again just before writing can tell the directory's problem (a write failure) from any
    other ValueError raised while it computes what to write (a bug, not the directory)."""


def check(path: str | os.PathLike[str], *, name: str, ours: Mapping[str, str | None]) -> Path:
    """Check that a run can write its output directory ``path``, without writing anything there.

    Parameters
    ----------
    path : path
        The output directory; it may exist (then it is replaced whole) or not (then it and any
        missing parents are created).
    name : str
        How the caller calls it, for the messages (``"--out"``, ``"out_dir"``).
    ours : mapping of str to str or None
        What a run writes at the top of the directory: a file name -> None, a subdirectory ->
        the suffix of its files, or :data:`STORES` for a subdirectory of experiment files and
        results stores.  An existing directory holding anything else is refused rather
        than replaced, so that no file the package did not write is ever deleted.

    Returns
    -------
    Path
        The absolute output path (symbolic links resolved).

    Raises
    ------
    OutputDirError
        A ValueError naming ``name`` and what is wrong: empty, not a directory, under a file,
        the current directory, holding other files, or a parent that cannot be written.
    """
    text = os.fspath(path)
    if not isinstance(text, str) or not text.strip():
        raise OutputDirError(f"{name} must name a directory, got {text!r}")
    out = Path(text).expanduser().resolve()
    cwd = Path.cwd().resolve()
    if out == cwd or out in cwd.parents:
        raise OutputDirError(f"{name} {text!r} is the current directory or holds it; the output directory is "
                             "replaced whole by each run: name a directory of its own")
    if out.exists() or out.is_symlink():
        if not out.is_dir():
            raise OutputDirError(f"{name} {text!r} exists and is not a directory")
        if not os.access(out, os.W_OK | os.X_OK):
            raise OutputDirError(f"{name} {text!r} is a read-only directory")
        stranger = _foreign_entry(out, ours)
        if stranger is not None:
            raise OutputDirError(f"{name} {text!r} holds {stranger}, which a run did not write; each run "
                                 "replaces the whole directory, so name an empty or new one")
    ancestor = out.parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise OutputDirError(f"{name} {text!r} is under {str(ancestor)!r}, which is not a directory")
    try:  # a write probe: permission bits do not bind root, a read-only mount does
        os.rmdir(tempfile.mkdtemp(dir=ancestor, prefix=".ditsmc-probe-"))
    except OSError as exc:
        raise OutputDirError(f"{name} {text!r}: cannot create files in {str(ancestor)!r} "
                             f"({exc.strerror or exc})") from None
    return out


def _foreign_entry(out: Path, ours: Mapping[str, str | None]) -> str | None:
    """The first entry of ``out`` that a run would not have written, or None."""
    for entry in sorted(out.iterdir()):
        if _is_temporary(entry.name):
            continue
        if entry.name not in ours:
            return repr(entry.name)
        kind = ours[entry.name]
        if (kind is None) != (entry.is_file() and not entry.is_symlink()):
            return repr(entry.name)
        if kind == STORES:
            stranger = _foreign_in_stores(entry)
            if stranger is not None:
                return repr(stranger)
        elif kind is not None:
            for sub in sorted(entry.iterdir()):
                if not (_is_temporary(sub.name) or (sub.suffix == kind and sub.is_file() and not sub.is_symlink())):
                    return repr(f"{entry.name}/{sub.name}")
    return None


#: The kind of a subdirectory of experiment files and results stores (``ours[name] = STORES``):
#: ``NAME.toml`` files and ``NAME/`` directories, each a store (``manifest.json``,
#: ``runs.jsonl``, ``metrics.csv`` and ``runs/*.npz``, and ``plots/*.png`` that ``ditsmc plot``
#: writes into a store), nothing else.
STORES = "stores"
_STORE_FILES = ("manifest.json", "runs.jsonl", "metrics.csv")


def _foreign_in_stores(folder: Path) -> str | None:
    def regular(p: Path) -> bool:
        return p.is_file() and not p.is_symlink()

    for sub in sorted(folder.iterdir()):
        name = f"{folder.name}/{sub.name}"
        if _is_temporary(sub.name) or (sub.suffix == ".toml" and regular(sub)):
            continue
        if not sub.is_dir() or sub.is_symlink() or not (sub / "manifest.json").is_file():
            return name
        for item in sorted(sub.iterdir()):
            if _is_temporary(item.name) or (item.name in _STORE_FILES and regular(item)):
                continue
            if item.name == "plots" and item.is_dir() and not item.is_symlink():
                # what ditsmc plot STORE writes (ditsmc.experiments.plot.plot_store): PNG files
                bad = [t for t in item.iterdir() if not (_is_temporary(t.name) or (t.suffix == ".png" and regular(t)))]
                if not bad:
                    continue
                return f"{name}/plots/{sorted(bad)[0].name}"
            if item.name == "runs" and item.is_dir() and not item.is_symlink():
                bad = [t for t in item.iterdir() if not (_is_temporary(t.name) or (t.suffix == ".npz" and regular(t)))]
                if not bad:
                    continue
                return f"{name}/runs/{sorted(bad)[0].name}"
            return f"{name}/{item.name}"
    return None


def _is_temporary(filename: str) -> bool:
    # ditsmc.results.atomic_write's temporary files, left by a process killed mid-write
    return filename.startswith(".") and filename.endswith(".tmp")


@contextmanager
def staged(out: Path) -> Iterator[Path]:
    """A fresh temporary sibling of ``out`` to write into; swapped in for ``out`` when the block
    ends normally, removed when it raises (KeyboardInterrupt included).

    ``out`` should have passed :func:`check`.
    """
    out.parent.mkdir(parents=True, exist_ok=True)
    _remove_abandoned(out)
    stage = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.{os.getpid()}.", suffix=_SUFFIX))
    try:
        yield stage
        os.chmod(stage, 0o777 & ~_umask())  # mkdtemp's 0700 would make the output private
        _swap_in(stage, out)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)  # after the swap: the previous output
        raise
    shutil.rmtree(stage, ignore_errors=True)


def _swap_in(stage: Path, out: Path) -> None:
    """Make ``stage`` the directory at ``out``; afterwards ``stage`` holds the previous output
    (if there was one) or nothing."""
    if not out.exists():
        os.rename(stage, out)  # atomic; fails rather than merge if ``out`` appeared meanwhile
        return
    if _exchange(stage, out):
        return
    old = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.{os.getpid()}.", suffix=_SUFFIX))
    os.rmdir(old)
    os.rename(out, old)
    try:
        os.rename(stage, out)
    except BaseException:
        os.rename(old, out)
        raise
    os.rename(old, stage)


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically (Linux renameat2 RENAME_EXCHANGE); False where unsupported."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        renameat2 = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return False
    renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    renameat2.restype = ctypes.c_int
    at_fdcwd, rename_exchange = -100, 2
    if renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.EOPNOTSUPP):
        return False  # an old kernel or a file system without it
    raise OSError(err, os.strerror(err), str(b))


def _remove_abandoned(out: Path) -> None:
    """Remove siblings staged by processes that no longer run (killed before they finished)."""
    for path in out.parent.glob(f".{glob.escape(out.name)}.*{_SUFFIX}"):
        pid = path.name[len(out.name) + 2:].split(".", 1)[0]
        if pid.isdigit() and int(pid) != os.getpid() and not _alive(int(pid)) and path.is_dir():
            shutil.rmtree(path, ignore_errors=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
