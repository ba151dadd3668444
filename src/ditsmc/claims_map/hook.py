"""``ditsmc reproduce``'s hook into the claims map: the map's settings for a study's
(:func:`settings_for`), the study with its map (:func:`with_claims_map`), the temporary sibling
of the output that holds the stores while it runs (:func:`sibling`, :func:`swept_beside`), and
the copy of the stores and the figures into the output (:func:`write`)."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path
from typing import Any

from .definition import MapSettings
from .drawing import draw
from .reading import ClaimsMap, read_map
from .sweeps import run_map

__all__ = ["settings_for", "sibling", "swept_beside", "with_claims_map", "write"]


def settings_for(study_settings: Any, *, seeds: int = MapSettings.seeds) -> MapSettings:
    """The map's settings for a study's: runs of min(120 s, the study's horizon) with the study's
    transient (20 s, or half a shorter horizon) and root seed."""
    duration = min(MapSettings.duration, float(study_settings.horizon))
    return MapSettings(duration=duration, transient=min(float(study_settings.transient), duration / 2),
                       seeds=seeds, seed=int(study_settings.seed))


def with_claims_map(study: Any, root: str | Path, settings: MapSettings = MapSettings(), *,
                    workers: int | None = None, log: Callable[[str], None] | None = None) -> Any:
    """``study`` with its claims map: :func:`run_map` into ``root``, then :func:`read_map`."""
    elapsed = run_map(root, settings, workers=workers, log=log)
    cmap = replace(read_map(root, settings), elapsed=elapsed)
    return replace(study, claims_map=cmap)


@contextmanager
def sibling(out: str | Path) -> Iterator[Path]:
    """A temporary sibling directory of ``out`` for the map's stores, that lives while the block
    runs and is removed after, also on error or Ctrl-C.  Named like :func:`ditsmc._outdir.staged`'s
    siblings, so that a sibling left by a killed run is removed by the next run into ``out``."""
    from .. import _outdir

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    root = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.{os.getpid()}.claims-map.",
                                 suffix=_outdir.PARTIAL_SUFFIX))
    try:
        yield root
    finally:
        shutil.rmtree(root, ignore_errors=True)


@contextmanager
def swept_beside(study: Any, out: str | Path, *, skip: bool = False,
                 log: Callable[[str], None] | None = None) -> Iterator[Any]:
    """``study`` with its claims map (:func:`settings_for` the study), swept into a :func:`sibling`
    of ``out`` that lives while the block runs (the output is written in it, :func:`write` copies
    the stores in).  ``skip``: yield ``study`` unchanged.  (``ditsmc reproduce`` runs the map's
    sweeps beside its other work instead: :func:`sweep_steps`, then :func:`read_map`.)
    """
    if skip:
        yield study
        return
    with sibling(out) as root:
        settings = settings_for(study.settings)
        if log is not None:
            log(f"claims map: {settings.describe()}")
        study = with_claims_map(study, root, settings)
        if log is not None:
            log(study.claims_map.summary_line())
        yield study


def write(cmap: ClaimsMap, out: str | Path, figures_dir: str | Path | None) -> tuple[list[Path], dict[str, Path]]:
    """Copy the map's experiment files and stores to ``out/claims_map`` and draw its figures
    into ``figures_dir`` (None: no figures, drawn elsewhere); returns (files written, figure key
    -> path)."""
    dest = Path(out) / "claims_map"
    shutil.copytree(cmap.root, dest)
    files = sorted(p for p in dest.rglob("*") if p.is_file())
    figs = draw(cmap, figures_dir) if figures_dir is not None else {}
    return files + list(figs.values()), figs
