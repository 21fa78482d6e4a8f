"""Every backend offers every Telemetry method, with the Protocol's parameters."""

from __future__ import annotations

import inspect

import pytest

from ballbot.telemetry import NullTelemetry, Telemetry

METHODS = [
    name for name, value in vars(Telemetry).items() if callable(value) and not name.startswith("_")
]


def backends() -> list[type]:
    """The backends installed here (the rerun one needs the viz extra)."""
    found: list[type] = [NullTelemetry]
    try:
        from ballbot.telemetry.rerun_backend import RerunTelemetry
    except ModuleNotFoundError:
        return found
    return [*found, RerunTelemetry]


@pytest.mark.parametrize("backend", backends(), ids=lambda b: b.__name__)
def test_a_backend_has_every_method_of_the_protocol_with_its_parameters(backend):
    assert {"text", "state", "surface", "camera", "balls", "scalar"} <= set(METHODS)
    for name in METHODS:
        wanted = list(inspect.signature(getattr(Telemetry, name)).parameters)
        assert list(inspect.signature(getattr(backend, name)).parameters) == wanted, name
