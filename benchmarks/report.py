"""What every benchmark does at the end: print its results against the targets, write JSON."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any


def print_table(results: dict[str, Any], targets: dict[str, tuple[str, Any]]) -> None:
    """One line per scalar result: key, value and target (``(op, value)``) where there is one.

    A section (a dict of scalars) prints as ``section.key`` lines; deeper ones are left to the
    JSON.
    """
    rows = []
    for key, value in results.items():
        if not isinstance(value, dict):
            rows.append((key, value))
        else:
            rows += [(f"{key}.{k}", v) for k, v in value.items() if not isinstance(v, dict)]
    width = max((len(k) for k, _ in rows), default=3) + 2
    print(f"{'key':<{width}} {'value':>10} {'target':>10}")
    for key, value in rows:
        op, target = targets.get(key, ("", ""))
        print(f"{key:<{width}} {value!s:>10} {op + str(target):>10}")


def finite(value: Any) -> Any:
    """``value`` with every NaN or infinity made None (strict JSON)."""
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [finite(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_json(path: Path, results: dict[str, Any]) -> None:
    """Write the results (strict JSON: NaN as null), creating the folder; say where."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(finite(results), indent=2) + "\n")
    print(f"wrote {path}")
