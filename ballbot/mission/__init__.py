"""The mission: the stack's seam (Driver, Brief, the event loop) and the drivers on it."""
