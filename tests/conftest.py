"""Imports tdrl_suite first so MUJOCO_GL=egl is set before any dm_control import."""

import tdrl_suite  # noqa: F401
