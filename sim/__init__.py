"""The MuJoCo digital twin: scene assembly, physics, rendering, sensors and SimRobot.

Import this package only where the ``sim`` extra is installed; it sets MUJOCO_GL to egl
(headless) unless the user chose otherwise, before MuJoCo is first imported.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
