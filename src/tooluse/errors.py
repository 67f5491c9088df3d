"""One error hierarchy for tooluse.

Every error is a :class:`ToolUseError`. Messages name the input, the value that was
seen and what would fix it, so a user can act on them without reading our code.
Errors that are about bad input also derive from :class:`ValueError`, so generic
callers that catch ``ValueError`` keep working.
"""

from __future__ import annotations


class ToolUseError(Exception):
    """Root of every error raised by tooluse."""


class ValidationError(ToolUseError, ValueError):
    """An input (array, argument, option) is malformed: wrong shape, NaN, out of range."""


class OutputPathError(ValidationError):
    """An output path cannot be written as given (a directory, under a file, one of the
    inputs, a dangling link, too long, an unknown extension); nothing was written."""


class DemonstrationError(ValidationError):
    """A recorded demonstration is unusable as it stands (bad timestamps, units, quaternions)."""


class SegmentationError(ToolUseError):
    """The activation or gripper signals cannot be split into manipulation primitives."""


class ModelError(ToolUseError):
    """A model cannot be learned or used for planning."""


class FileFormatError(ToolUseError):
    """A file cannot be read: corrupt, truncated, of the wrong kind."""


class SchemaVersionError(FileFormatError):
    """A file was written with a ``schema_version`` this version of tooluse does not read."""


class UnreachableError(ToolUseError):
    """A target pose is outside what the robot can reach (checked before any motion)."""


class SimulationError(ToolUseError):
    """The simulated robot or scene cannot be built or run as asked."""


class BagError(FileFormatError):
    """A ROS bag is missing a topic, has the wrong message type, or is damaged."""


class PerceptionError(ToolUseError):
    """The action point could not be detected in a camera image."""


class MissingDependencyError(ToolUseError, ImportError):
    """An optional dependency is needed for this feature and is not installed."""

    def __init__(self, package: str, extra: str, feature: str) -> None:
        self.package = package
        self.extra = extra
        super().__init__(
            f"{feature} needs the optional package '{package}', which is not installed; "
            f"install it with: pip install 'tooluse[{extra}]'"
        )


__all__ = [
    "BagError",
    "DemonstrationError",
    "FileFormatError",
    "MissingDependencyError",
    "ModelError",
    "OutputPathError",
    "PerceptionError",
    "SchemaVersionError",
    "SegmentationError",
    "SimulationError",
    "ToolUseError",
    "UnreachableError",
    "ValidationError",
]
