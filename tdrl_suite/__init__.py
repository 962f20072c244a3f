"""tdrl_suite: T-DRL for the ADROIT hand (tasks, perception, models, agents)."""

import ctypes
import importlib.util
import os
import sys
import warnings

# Headless rendering by default: Mesa's EGL works on machines without a display.
# Must be set before dm_control (or mujoco.egl) is first imported; a user's own
# choice of backend always wins.
os.environ.setdefault("MUJOCO_GL", "egl")
if os.environ["MUJOCO_GL"] == "egl":
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")


def _load_triton_before_mesa():
    """Loads PyTorch's triton library, if installed, before dm_control initialises EGL.

    dm_control opens the EGL display when it is imported, and Mesa's software renderer
    then loads its own LLVM; triton's library, loaded after it, binds to those LLVM
    symbols and crashes (a segfault the first time PyTorch compiles or imports triton).
    Loaded first, triton keeps its own. Without triton this does nothing.
    """
    spec = importlib.util.find_spec("triton")
    library = spec and spec.origin and os.path.join(os.path.dirname(spec.origin), "_C", "libtriton.so")
    if not library or not os.path.exists(library):
        return
    if "dm_control.mujoco" in sys.modules:
        warnings.warn(
            "dm_control was imported before tdrl_suite with MUJOCO_GL=egl, so PyTorch's triton "
            "may crash when it loads; import tdrl_suite (or triton) before dm_control",
            RuntimeWarning, stacklevel=3)
        return
    ctypes.CDLL(library)


if os.environ["MUJOCO_GL"] == "egl":
    _load_triton_before_mesa()

__version__ = "0.1.0"
