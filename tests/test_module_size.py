"""Sizes the house keeps (STYLE.md), in the stack and the twin.

No module over 500 lines, no function over 60: a god module or a page-long function is split,
not grandfathered.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).parent.parent
MAX_MODULE_LINES = 500
MAX_FUNCTION_LINES = 60


def too_long(path: str, source: str) -> list[str]:
    """What in a module is over the limits (functions counted with their docstrings)."""
    found = []
    lines = len(source.splitlines())
    if lines > MAX_MODULE_LINES:
        found.append(f"{path}: {lines} lines")
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            length = node.end_lineno - node.lineno + 1
            if length > MAX_FUNCTION_LINES:
                found.append(f"{path}:{node.lineno} {node.name}: {length} lines")
    return found


@pytest.mark.parametrize(
    "path",
    [p for package in ("ballbot", "sim") for p in sorted((ROOT / package).rglob("*.py"))],
    ids=lambda p: str(p.relative_to(ROOT)),
)
def test_modules_and_functions_stay_small(path):
    assert too_long(str(path.relative_to(ROOT)), path.read_text()) == []


def test_an_oversized_module_or_function_is_caught():
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_FUNCTION_LINES))
    assert too_long("f.py", f"def f():\n{body}\n") == ["f.py:1 f: 61 lines"]
    assert too_long("m.py", "x = 1\n" * (MAX_MODULE_LINES + 1)) == ["m.py: 501 lines"]
    assert too_long("ok.py", "def f():\n    return 1\n") == []
