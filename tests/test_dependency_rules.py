"""The house's dependency rules (DESIGN.md, README), checked on the imports of every module.

Each rule is a function of a module's path and source that lists what it breaks; the rules run
over every module of the tree, and each is shown to catch a module that breaks it.
"""

from __future__ import annotations

import ast
from collections.abc import Callable
from pathlib import Path

import pytest

ROOT = Path(__file__).parent.parent
TWIN = ("sim", "mujoco", "dm_control", "firmware_emulator")
# Facts: modules that import nothing of the stack but each other.
FACTS = (
    "ballbot.geometry",
    "ballbot.config",
    "ballbot.court_raster",
    "ballbot.transcendental",
    "ballbot.products",
    "ballbot.distance_map",
)
# What the twin may see of the stack: the HAL, the telemetry interface, the facts, the scenario
# descriptions and the stack's seam (Driver, Brief, the loop); never its algorithms.
SIM_MAY_IMPORT = (
    "ballbot.hal",
    "ballbot.telemetry",
    *FACTS,
    "ballbot.scenario",
    "ballbot.mission.driver",
    "ballbot.mission.brief",
    "firmware_emulator",
)
# The stack's layers, lowest first: a package imports its own modules and lower layers only.
LAYERS = (
    FACTS,
    ("ballbot.hal",),
    ("ballbot.telemetry", "ballbot.table_files"),
    ("ballbot.perception", "ballbot.planning"),
    ("ballbot.localization",),
    ("ballbot.control",),
    ("ballbot.mission",),
    ("ballbot.scenario",),
    ("ballbot.cli",),
)


def imports_of(source: str) -> list[tuple[str, bool]]:
    """(module, at top level) for every absolute import in a module's source."""
    tree = ast.parse(source)
    top_level = {id(node) for node in tree.body}
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(alias.name, id(node) in top_level) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.append((node.module, id(node) in top_level))
    return found


def module_name(path: str) -> str:
    """``ballbot/hal/robot.py`` -> ``ballbot.hal.robot`` (packages without ``__init__``)."""
    return path.removesuffix(".py").removesuffix("/__init__").replace("/", ".")


def within(module: str, packages: tuple[str, ...]) -> bool:
    """Whether ``module`` is one of ``packages`` or inside one."""
    return any(module == p or module.startswith(p + ".") for p in packages)


def root_of(module: str) -> str:
    return module.split(".")[0]


Rule = Callable[[str, str], list[str]]


def stack_never_imports_the_twin(path: str, source: str) -> list[str]:
    """ballbot/ runs on the robot: only ``ballbot/cli/sim.py`` imports the twin, lazily."""
    return [
        f"{path} imports {module}"
        for module, top_level in imports_of(source)
        if root_of(module) in TWIN and (path != "ballbot/cli/sim.py" or top_level)
    ]


def twin_sees_only_the_hal_the_facts_and_the_seam(path: str, source: str) -> list[str]:
    """sim/ is the world, not the brain: none of the stack's algorithms."""
    return [
        f"{path} imports {module}"
        for module, _ in imports_of(source)
        if root_of(module) == "ballbot" and not within(module, SIM_MAY_IMPORT)
    ]


def firmware_sees_only_the_wire_protocol(path: str, source: str) -> list[str]:
    """firmware_emulator/ shares one definition with the stack: the wire format."""
    return [
        f"{path} imports {module}"
        for module, _ in imports_of(source)
        if root_of(module) in ("sim", "mujoco", "dm_control")
        or (root_of(module) == "ballbot" and module != "ballbot.hal.protocol")
    ]


def layers_import_only_downwards(path: str, source: str) -> list[str]:
    """A layer of the stack imports its own package and lower layers, nothing above or beside.

    So the HAL sees only the facts below it, and the algorithm cores never the mission.
    """
    me = module_name(path)
    level = next((i for i, layer in enumerate(LAYERS) if within(me, layer)), None)
    if level is None:
        return []
    # The facts are one layer that may import itself; other layers, their own package.
    own = LAYERS[0] if level == 0 else tuple(p for p in LAYERS[level] if within(me, (p,)))
    allowed = (*own, *(p for layer in LAYERS[:level] for p in layer))
    return [
        f"{path} imports {module}"
        for module, _ in imports_of(source)
        if root_of(module) == "ballbot" and module != "ballbot" and not within(module, allowed)
    ]


def only_the_composition_reads_scenarios(path: str, source: str) -> list[str]:
    """The stack is told a Brief: of ballbot/, only the CLI and the package itself import it."""
    if path.startswith(("ballbot/cli/", "ballbot/scenario/")) or not path.startswith("ballbot/"):
        return []
    return [
        f"{path} imports {module}"
        for module, _ in imports_of(source)
        if within(module, ("ballbot.scenario",))
    ]


def rerun_stays_an_extra(path: str, source: str) -> list[str]:
    """Only the backend's modules (``telemetry/rerun_*``) import rerun, and only they import them.

    Only the composition module imports the backend, lazily.

    The robot has no rerun (there is no 32-bit ARM wheel).
    """
    backend = "ballbot.telemetry.rerun_backend"
    in_backend = path.startswith("ballbot/telemetry/rerun_")
    broken = []
    for module, top_level in imports_of(source):
        if root_of(module) == "rerun" and not in_backend:
            broken.append(f"{path} imports {module}")
        if module.startswith("ballbot.telemetry.rerun_") and module != backend and not in_backend:
            broken.append(f"{path} imports {module}")
        if module == backend and (path != "ballbot/cli/compose.py" or top_level):
            broken.append(f"{path} imports {module}")
    return broken


def no_global_random_state(path: str, source: str) -> list[str]:
    """Randomness is an argument: never numpy's global generator."""
    calls = ("seed", "rand", "randn", "normal", "uniform", "choice", "random", "integers")
    return [
        f"{path} uses np.random.{call}("
        for call in calls
        if f"np.random.{call}(" in source or f"numpy.random.{call}(" in source
    ]


# What gives other bits on another machine (ballbot/transcendental.py, ballbot/products.py): the
# C library's and numpy's transcendental functions (glibc's x86-64 FMA variants, numpy's SIMD
# ones), and BLAS/LAPACK products (OpenBLAS on a PC, the reference BLAS on the robot). The
# stack calls these only through those two modules.
MACHINE_DEPENDENT = {
    "np": ("sin", "cos", "tan", "arctan", "arctan2", "exp", "log", "power", "hypot", "dot",
           "matmul", "einsum", "inner", "vdot", "tensordot"),
    "math": ("sin", "cos", "tan", "atan", "atan2", "exp", "log", "pow"),
    "linalg": ("norm", "solve", "inv", "det", "eigvalsh", "eigh", "eig", "svd", "lstsq"),
}  # fmt: skip
# Off the robot's per-frame path: calibration-time fits, the kinematic fake's camera, the CLI's
# plots and the rerun scene (viewed on a PC).
MACHINE_DEPENDENT_ALLOWED = (
    "ballbot/transcendental.py",
    "ballbot/products.py",
    "ballbot/hal/stereo_calibration.py",
    "ballbot/hal/flat_court_camera.py",
    "ballbot/telemetry/rerun_scene.py",
    "ballbot/cli/",
)


def _machine_dependent_call(node: ast.AST) -> str | None:
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.MatMult):
        return "the @ operator"
    if not isinstance(node, ast.Attribute):
        return None
    owner = node.value
    if isinstance(owner, ast.Name):
        name = {"numpy": "np"}.get(owner.id, owner.id)
        if node.attr in MACHINE_DEPENDENT.get(name, ()):
            return f"{owner.id}.{node.attr}"
    linalg = isinstance(owner, ast.Attribute) and owner.attr == "linalg"
    if linalg and node.attr in MACHINE_DEPENDENT["linalg"]:
        return f"linalg.{node.attr}"
    return None


def machine_dependent_math_only_through_its_modules(path: str, source: str) -> list[str]:
    """``math.sin``, ``np.sin``, ``a @ b``, ``np.linalg.solve`` differ in the last bits by machine.

    ``tm.sin`` and ``pr.matmul`` do not: a twin run recorded on a PC replays on the robot to the
    bit (``scripts/armhf_check.sh``).
    """
    if path.startswith(MACHINE_DEPENDENT_ALLOWED):
        return []
    broken = []
    for node in ast.walk(ast.parse(source)):
        found = _machine_dependent_call(node)
        if found is not None:
            broken.append(f"{path}:{node.lineno} uses {found}")
        elif isinstance(node, ast.ImportFrom) and node.module in ("numpy", "math"):
            names = MACHINE_DEPENDENT["np" if node.module == "numpy" else "math"]
            broken += [
                f"{path}:{node.lineno} imports {node.module}.{alias.name}"
                for alias in node.names
                if alias.name in names
            ]
    return broken


RULES: dict[str, tuple[Rule, tuple[str, ...]]] = {
    "stack_never_imports_the_twin": (stack_never_imports_the_twin, ("ballbot",)),
    "twin_sees_only_the_hal_the_facts_and_the_seam": (
        twin_sees_only_the_hal_the_facts_and_the_seam,
        ("sim",),
    ),
    "firmware_sees_only_the_wire_protocol": (
        firmware_sees_only_the_wire_protocol,
        ("firmware_emulator",),
    ),
    "layers_import_only_downwards": (layers_import_only_downwards, ("ballbot",)),
    "only_the_composition_reads_scenarios": (only_the_composition_reads_scenarios, ("ballbot",)),
    "rerun_stays_an_extra": (rerun_stays_an_extra, ("ballbot",)),
    "no_global_random_state": (no_global_random_state, ("ballbot", "sim", "firmware_emulator")),
    "machine_dependent_math_only_through_its_modules": (
        machine_dependent_math_only_through_its_modules,
        ("ballbot",),
    ),
}


def cases() -> list[tuple[str, Path]]:
    return [
        (name, path)
        for name, (_, packages) in RULES.items()
        for package in packages
        for path in sorted((ROOT / package).rglob("*.py"))
    ]


@pytest.mark.parametrize(
    ("rule", "path"), cases(), ids=lambda v: str(v.relative_to(ROOT)) if isinstance(v, Path) else v
)
def test_every_module_keeps_the_rule(rule, path):
    check, _ = RULES[rule]
    assert check(str(path.relative_to(ROOT)), path.read_text()) == []


# Each rule, broken: (rule, module path, source). Every one must be caught.
BROKEN = [
    ("stack_never_imports_the_twin", "ballbot/mission/x.py", "import mujoco\n"),
    ("stack_never_imports_the_twin", "ballbot/cli/sim.py", "from sim.runner import run\n"),
    ("stack_never_imports_the_twin", "ballbot/cli/plan.py", "def f():\n    import sim\n"),
    (
        "twin_sees_only_the_hal_the_facts_and_the_seam",
        "sim/x.py",
        "from ballbot.localization.mcl import MonteCarloLocalization\n",
    ),
    (
        "twin_sees_only_the_hal_the_facts_and_the_seam",
        "sim/x.py",
        "import ballbot.mission.script\n",
    ),
    (
        "firmware_sees_only_the_wire_protocol",
        "firmware_emulator/x.py",
        "import ballbot.hal.robot\n",
    ),
    (
        "layers_import_only_downwards",
        "ballbot/hal/x.py",
        "from ballbot.perception.camera import project_points\n",
    ),
    ("layers_import_only_downwards", "ballbot/hal/x.py", "from ballbot.telemetry import T\n"),
    ("layers_import_only_downwards", "ballbot/geometry.py", "from ballbot.hal import robot\n"),
    ("layers_import_only_downwards", "ballbot/planning/x.py", "import ballbot.perception.stereo\n"),
    (
        "layers_import_only_downwards",
        "ballbot/localization/x.py",
        "from ballbot.mission import m\n",
    ),
    (
        "only_the_composition_reads_scenarios",
        "ballbot/localization/x.py",
        "from ballbot.scenario import Scenario\n",
    ),
    ("only_the_composition_reads_scenarios", "ballbot/mission/x.py", "import ballbot.scenario\n"),
    ("rerun_stays_an_extra", "ballbot/localization/x.py", "import rerun as rr\n"),
    (
        "rerun_stays_an_extra",
        "ballbot/cli/compose.py",
        "from ballbot.telemetry.rerun_backend import RerunTelemetry\n",
    ),
    (
        "rerun_stays_an_extra",
        "ballbot/mission/x.py",
        "from ballbot.telemetry.rerun_scene import POSE_RGB\n",
    ),
    ("no_global_random_state", "sim/x.py", "x = np.random.normal(0, 1)\n"),
    ("machine_dependent_math_only_through_its_modules", "ballbot/x.py", "c = np.cos(p[:, 2])\n"),
    ("machine_dependent_math_only_through_its_modules", "ballbot/x.py", "f = numpy.arctan2\n"),
    ("machine_dependent_math_only_through_its_modules", "ballbot/x.py", "from numpy import exp\n"),
    ("machine_dependent_math_only_through_its_modules", "ballbot/x.py", "c = math.cos(heading)\n"),
    ("machine_dependent_math_only_through_its_modules", "ballbot/x.py", "from math import atan2\n"),
    ("machine_dependent_math_only_through_its_modules", "ballbot/x.py", "d = np.hypot(x, y)\n"),
    ("machine_dependent_math_only_through_its_modules", "ballbot/x.py", "q = (p - t) @ r\n"),
    ("machine_dependent_math_only_through_its_modules", "ballbot/x.py", "n = np.linalg.norm(v)\n"),
    (
        "machine_dependent_math_only_through_its_modules",
        "ballbot/x.py",
        "x = numpy.linalg.solve(a, b)\n",
    ),
    (
        "machine_dependent_math_only_through_its_modules",
        "ballbot/x.py",
        "d = np.einsum('ij,ij->i', a, b)\n",
    ),
]


@pytest.mark.parametrize(("rule", "path", "source"), BROKEN, ids=[f"{r}:{p}" for r, p, _ in BROKEN])
def test_a_broken_rule_is_caught(rule, path, source):
    check, _ = RULES[rule]
    assert check(path, source), f"{rule} let {path} through"


# And the same rules let through what they allow.
ALLOWED = [
    ("stack_never_imports_the_twin", "ballbot/cli/sim.py", "def f():\n    import sim.runner\n"),
    ("layers_import_only_downwards", "ballbot/hal/x.py", "from ballbot.geometry import Robot\n"),
    ("layers_import_only_downwards", "ballbot/mission/x.py", "import ballbot.localization.mcl\n"),
    ("only_the_composition_reads_scenarios", "ballbot/cli/sim.py", "import ballbot.scenario\n"),
    ("only_the_composition_reads_scenarios", "sim/world.py", "import ballbot.scenario\n"),
    (
        "twin_sees_only_the_hal_the_facts_and_the_seam",
        "sim/x.py",
        "from ballbot.mission.driver import run_driver\n",
    ),
    (
        "machine_dependent_math_only_through_its_modules",
        "ballbot/x.py",
        "c = tm.cos(tm.hypot(x, y))\n",
    ),
    (
        "machine_dependent_math_only_through_its_modules",
        "ballbot/x.py",
        "q = pr.matmul(p - t, r) + math.sqrt(2.0)\n",
    ),
    ("machine_dependent_math_only_through_its_modules", "ballbot/transcendental.py", "np.sin(x)\n"),
    ("machine_dependent_math_only_through_its_modules", "ballbot/products.py", "a @ b\n"),
]


@pytest.mark.parametrize(
    ("rule", "path", "source"), ALLOWED, ids=[f"{r}:{p}" for r, p, _ in ALLOWED]
)
def test_what_a_rule_allows_passes(rule, path, source):
    check, _ = RULES[rule]
    assert check(path, source) == []
