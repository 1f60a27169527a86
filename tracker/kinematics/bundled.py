"""The robots bundled with tracker: the URDFs of the top-level ``robots/`` folder, shipped
inside the package as ``tracker/robots/`` (see pyproject.toml), loadable by name
(``load_chain("spatial_3r")``) from any folder.

In a source checkout (or an editable install) the files are read from ``robots/`` beside the
package; in an installed wheel from ``tracker/robots/``.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent.parent  # the tracker package
_CANDIDATES = (_PACKAGE / "robots", _PACKAGE.parent / "robots")


def robots_dir() -> Path | None:
    """The folder holding the bundled URDFs, or None when none is found."""
    for folder in _CANDIDATES:
        if folder.is_dir() and any(folder.glob("*.urdf")):
            return folder
    return None


def bundled_names() -> list[str]:
    """Names of the bundled robots (the URDF file stems), sorted."""
    folder = robots_dir()
    return sorted(p.stem for p in folder.glob("*.urdf")) if folder is not None else []


def bundled_urdf(name: str) -> Path | None:
    """The bundled URDF called ``name`` (without ``.urdf``), or None."""
    folder = robots_dir()
    if folder is None:
        return None
    path = folder / f"{name}.urdf"
    return path if path.is_file() else None
