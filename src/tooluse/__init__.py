"""tooluse: teach a dual-arm robot with parallel grippers to use human hand tools.

The learning core (``frames`` .. ``plan``) needs only numpy and scipy; the simulation
(``tooluse.sim``) imports MuJoCo and mink on demand.
"""

import os as _os

# MuJoCo picks its OpenGL backend when it is first imported. Without a display, GLFW cannot
# open a context and rendering dies with a FatalError, so default to headless EGL (CPU).
# An explicit MUJOCO_GL (egl, osmesa, glfw) is always respected.
if "MUJOCO_GL" not in _os.environ and not _os.environ.get("DISPLAY"):
    _os.environ["MUJOCO_GL"] = "egl"

from tooluse.errors import ToolUseError

__version__ = "0.1.0"

__all__ = ["ToolUseError", "__version__"]
