"""The one place that imports the Rerun SDK (optional extra ``viz``)."""

from __future__ import annotations

from typing import Any

from tooluse.errors import MissingDependencyError


def import_rerun(feature: str = "the 3-D viewer (tooluse view)") -> Any:
    """The ``rerun`` module, or :class:`MissingDependencyError` naming the extra."""
    try:
        import rerun
    except ImportError as exc:
        raise MissingDependencyError("rerun-sdk", "viz", feature) from exc
    return rerun


def rerun_available() -> bool:
    """Whether the Rerun SDK imports (without raising)."""
    try:
        import_rerun()
    except MissingDependencyError:
        return False
    return True


__all__ = ["import_rerun", "rerun_available"]
