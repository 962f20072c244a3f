"""tdrl_suite: T-DRL for the ADROIT hand (tasks, perception, models, agents)."""

import os

# Headless rendering by default: Mesa's EGL works on machines without a display.
# Must be set before dm_control (or mujoco.egl) is first imported; a user's own
# choice of backend always wins.
os.environ.setdefault("MUJOCO_GL", "egl")
if os.environ["MUJOCO_GL"] == "egl":
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

__version__ = "0.1.0"
