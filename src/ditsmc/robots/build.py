"""Write the shipped URDF and MJCF files from :mod:`ditsmc.robots.specs`:
``python -m ditsmc.robots.build`` (``tests/test_robots.py`` checks the files are up to date)."""

from __future__ import annotations

from pathlib import Path

from ..arms.writer import write_mjcf, write_urdf
from .specs import SPECS


def files() -> dict[str, str]:
    """File name -> text of every shipped file."""
    out = {}
    for name, make in SPECS.items():
        spec = make()
        out[f"{name}.urdf"] = write_urdf(spec)
        out[f"{name}.xml"] = write_mjcf(spec)
    return out


def main() -> None:
    here = Path(__file__).parent
    for fname, text in files().items():
        (here / fname).write_text(text)
        print(f"wrote {here / fname}")


if __name__ == "__main__":
    main()
