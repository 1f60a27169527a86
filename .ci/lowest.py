#!/usr/bin/env python3
"""Print a pip constraints file that pins every ``>=`` bound in pyproject.toml to its lower bound.

It covers the base dependencies and the ``test`` extra: ``name>=1.2`` becomes ``name==1.2``.
Requirements without a lower bound (``ruff==0.17.7``) pin themselves and are left out. CI installs
the project with ``pip install -c`` this file, so the oldest releases the bounds claim are the ones
tested.

    python3 .ci/lowest.py [pyproject.toml] > lowest.txt
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import tomllib  # Python 3.11+: CI runs it on 3.11

# name, optional [extras], then the specifiers up to an optional "; marker"
REQUIREMENT = re.compile(r"^\s*([A-Za-z0-9][A-Za-z0-9._-]*)\s*(?:\[[^\]]*\])?\s*([^;]*)(?:;(.*))?$")


def lower_bounds(pyproject: Path) -> list[str]:
    project = tomllib.loads(pyproject.read_text())["project"]
    requirements = list(project.get("dependencies", []))
    requirements += project.get("optional-dependencies", {}).get("test", [])
    pins: dict[str, str] = {}
    for requirement in requirements:
        match = REQUIREMENT.match(requirement)
        if match is None:
            raise SystemExit(f"lowest.py: cannot read the requirement {requirement!r}")
        name, specifiers, marker = match.groups()
        line = f"; {marker.strip()}" if marker else ""
        for specifier in specifiers.split(","):
            specifier = specifier.strip()
            if specifier.startswith(">="):
                key = re.sub(r"[-_.]+", "-", name).lower()
                version = specifier[2:].strip()
                if key in pins and pins[key] != f"{key}=={version}{line}":
                    raise SystemExit(f"lowest.py: two lower bounds for {name}: {pins[key]} and {version}")
                pins[key] = f"{key}=={version}{line}"
    return [pins[key] for key in sorted(pins)]


def main() -> None:
    pyproject = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parent.parent / "pyproject.toml"
    print("\n".join(lower_bounds(pyproject)))


if __name__ == "__main__":
    main()
