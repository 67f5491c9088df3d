"""tooluse: teach a dual-arm robot with parallel grippers to use human hand tools.

The learning core (``frames`` .. ``plan``) needs only numpy and scipy; the simulation
(``tooluse.sim``) imports MuJoCo and mink on demand.
"""

from tooluse.errors import ToolUseError

__version__ = "0.1.0"

__all__ = ["ToolUseError", "__version__"]
