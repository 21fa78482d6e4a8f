"""The house's dependency rules (DESIGN.md), checked on the import statements of every module."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).parent.parent

# sim/ sees the HAL, the telemetry interface and the stack's facts and descriptions, never its
# algorithms.
SIM_MAY_IMPORT = (
    "ballbot.hal",
    "ballbot.telemetry",
    "ballbot.geometry",
    "ballbot.scenario",
    "ballbot.court_raster",
    "ballbot.config",
    "firmware_emulator",
)
TWIN = ("sim", "mujoco", "dm_control", "firmware_emulator")


def imports_of(path: Path) -> list[tuple[str, bool]]:
    """(module, at top level) for every import in a file."""
    tree = ast.parse(path.read_text())
    top_level = {id(node) for node in tree.body}
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(alias.name, id(node) in top_level) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.append((node.module, id(node) in top_level))
    return found


def modules(package: str) -> list[Path]:
    return sorted((ROOT / package).rglob("*.py"))


def root_of(module: str) -> str:
    return module.split(".")[0]


@pytest.mark.parametrize("path", modules("ballbot"), ids=lambda p: str(p.relative_to(ROOT)))
def test_the_stack_never_imports_the_twin(path):
    for module, top_level in imports_of(path):
        if root_of(module) in TWIN:
            # Only the composition root may, and only lazily inside the sim subcommands.
            assert path.name == "cli.py" and not top_level, f"{path} imports {module}"


@pytest.mark.parametrize("path", modules("sim"), ids=lambda p: str(p.relative_to(ROOT)))
def test_the_twin_sees_only_the_hal_and_the_facts(path):
    for module, _ in imports_of(path):
        if root_of(module) == "ballbot":
            assert module.startswith(SIM_MAY_IMPORT), f"{path} imports {module}"


@pytest.mark.parametrize(
    "path", modules("firmware_emulator"), ids=lambda p: str(p.relative_to(ROOT))
)
def test_the_firmware_imports_nothing_of_the_stack_but_the_wire_protocol(path):
    for module, _ in imports_of(path):
        assert root_of(module) not in ("sim", "mujoco", "dm_control")
        if root_of(module) == "ballbot":
            assert module == "ballbot.hal.protocol", f"{path} imports {module}"


def test_no_module_uses_numpys_global_random_state():
    for package in ("ballbot", "sim", "firmware_emulator"):
        for path in modules(package):
            source = path.read_text()
            for call in (
                "np.random.seed(",
                "np.random.rand(",
                "np.random.normal(",
                "np.random.uniform(",
                "np.random.choice(",
            ):
                assert call not in source, f"{path} uses {call}"


@pytest.mark.parametrize("path", modules("ballbot"), ids=lambda p: str(p.relative_to(ROOT)))
def test_rerun_stays_an_extra(path):
    """Only the backend imports rerun; only the CLI imports the backend, lazily.

    The robot has no rerun (there is no 32-bit ARM wheel).
    """
    backend = "ballbot.telemetry.rerun_backend"
    for module, top_level in imports_of(path):
        if root_of(module) == "rerun":
            assert path.name == "rerun_backend.py", f"{path} imports {module}"
        if module == backend:
            assert path.name == "cli.py" and not top_level, f"{path} imports {module}"
