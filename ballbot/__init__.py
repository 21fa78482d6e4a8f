"""Ballbot: the tennis ball-boy robot stack (perception, localization, planning, control)."""

__version__ = "0.1.0"
