"""The pyproject's robot-side floors admit Debian bookworm's versions (the PandaBoard's)."""

from __future__ import annotations

import tomllib
from pathlib import Path

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

ROOT = Path(__file__).parent.parent
CONSTRAINTS = ROOT / "deploy" / "bookworm-constraints.txt"


def pins(text: str) -> dict[str, Version]:
    """``name==version`` lines (comments and blank lines skipped), by canonical name."""
    found = {}
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, _, version = line.partition("==")
            assert version, f"{CONSTRAINTS.name}: {line!r} is not name==version"
            found[canonicalize_name(name)] = Version(version)
    return found


def robot_requirements() -> list[Requirement]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    return [Requirement(text) for text in project["dependencies"]]


def test_every_robot_dependency_is_pinned_to_bookworm_and_its_floor_admits_the_pin():
    pinned = pins(CONSTRAINTS.read_text())
    for requirement in robot_requirements():
        name = canonicalize_name(requirement.name)
        assert name in pinned, f"{requirement.name} has no bookworm pin in {CONSTRAINTS.name}"
        assert requirement.specifier.contains(pinned[name]), (
            f"pyproject.toml's {requirement} excludes bookworm's {name} {pinned[name]}"
        )


def test_the_pins_are_bookworms_numpy_and_opencv():
    """The versions DESIGN.md names for the robot: numpy 1.24, OpenCV 4.6."""
    pinned = pins(CONSTRAINTS.read_text())
    assert pinned["numpy"].release[:2] == (1, 24)
    assert pinned["opencv-python-headless"].release[:2] == (4, 6)
