"""The mission: what the robot does with what it perceives (for now, scripted drives)."""
