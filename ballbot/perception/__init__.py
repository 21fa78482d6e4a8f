"""Perception: the camera model, and (later) court-line and ball detection, stereo and tracking."""
