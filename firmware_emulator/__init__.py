"""The Arduino Mega base-controller firmware, in Python.

It imports nothing from the stack but the wire protocol (once that exists): the firmware is a
separate program on a separate chip.
"""
