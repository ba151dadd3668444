"""The notice before a compilation (ditsmc._compile_notice): printed when numba's cache is cold,
once per kernel and process, and not when the kernel is loaded or cached on disk."""

from __future__ import annotations

import importlib.util
import subprocess
import sys

from ditsmc import _compile_notice as notice

KERNEL = """
from numba import njit

@njit(cache=True)
def add_one(x):
    return x + 1
"""


def load(path):
    spec = importlib.util.spec_from_file_location(f"kernel_{abs(hash(str(path)))}", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_announced_once_when_the_cache_is_cold(tmp_path, capsys):
    path = tmp_path / "kernel_mod.py"
    path.write_text(KERNEL)
    mod = load(path)
    assert notice.will_compile(mod.add_one)
    notice.announce_compile(mod.add_one, "the test kernel", "a moment")
    notice.announce_compile(mod.add_one, "the test kernel", "a moment")
    assert capsys.readouterr().err == ("ditsmc: compiling the test kernel (first run only: numba caches it "
                                       "for the next runs; a moment)\n")
    assert mod.add_one(1) == 2
    assert not notice.will_compile(mod.add_one)  # loaded in this process
    # a fresh process finds it in numba's on-disk cache: no notice
    probe = (f"import importlib.util, sys; sys.path.insert(0, {str(tmp_path)!r}); import kernel_mod; "
             "from ditsmc._compile_notice import will_compile; print(will_compile(kernel_mod.add_one))")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_unreadable_internals_announce_rather_than_stay_silent():
    assert notice.will_compile(object())
