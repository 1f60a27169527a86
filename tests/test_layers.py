"""The house's layers: every module of tracker imports only from its own floor or the floors below,
lazily or not, and every subpackage ships in the wheel."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

tomllib = pytest.importorskip("tomllib")  # Python 3.11+

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "tracker"

# lowest first; a module may import from its own floor and any floor below
FLOORS = [
    ["tracker.exceptions"],
    ["tracker.checks", "tracker.files", "tracker.compiling"],
    ["tracker.kinematics"],
    ["tracker.paths"],
    ["tracker.tracking"],
    ["tracker.timing"],
    ["tracker.control"],
    ["tracker.pose"],
    ["tracker.viewer"],
    ["tracker.paper"],
    ["tracker.cli"],
]


def floor(module: str) -> int:
    """The floor of a module: that of the longest unit it belongs to; the package root is the top."""
    for level, units in enumerate(FLOORS):
        if any(module == unit or module.startswith(unit + ".") for unit in units):
            return level
    assert module == "tracker", f"{module} belongs to no floor: add it to FLOORS"
    return len(FLOORS)


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path: Path) -> set[str]:
    """Every module of tracker that ``path`` imports, at its top or inside a function."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            if module.split(".")[0] != "tracker":
                continue
            for alias in node.names:  # `from . import x` imports the module tracker.x
                submodule = f"{module}.{alias.name}"
                known = (PACKAGE.parent / submodule.replace(".", "/")).with_suffix(".py").exists() or (
                    PACKAGE.parent / submodule.replace(".", "/") / "__init__.py"
                ).exists()
                found.add(submodule if known else module)
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.split(".")[0] == "tracker"}
    return found


MODULES = sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)


@pytest.mark.parametrize("path", MODULES, ids=lambda p: module_name(p))
def test_every_import_runs_down_or_across(path):
    here = module_name(path)
    upward = {m: floor(m) for m in imports(path) if floor(m) > floor(here)}
    assert upward == {}, f"{here} (floor {floor(here)}) imports from floors above it: {upward}"


def test_every_subpackage_is_in_the_wheel():
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    folders = {module_name(p) for p in PACKAGE.rglob("__init__.py") if "__pycache__" not in p.parts}
    assert folders <= listed, f"subpackages missing from pyproject.toml's packages: {sorted(folders - listed)}"
    assert listed - folders == {"tracker.robots"}, sorted(listed - folders)
