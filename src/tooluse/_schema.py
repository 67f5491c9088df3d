"""Names shared by every file format: arms, tools, schema versions."""

from __future__ import annotations

import re
from collections.abc import Collection
from typing import Any

from tooluse._validate import seen
from tooluse.errors import SchemaVersionError, ValidationError

ARMS: tuple[str, str] = ("left", "right")
#: The built-in tools (the simulator ships a spec for each). The learning core takes any
#: tool name (:func:`check_tool`); only the simulator needs a spec for it.
TOOLS: tuple[str, ...] = ("glue-pen", "drill", "tacker")
#: A tool name: lower-case letters and digits, words joined by single hyphens.
TOOL_NAME_PATTERN = re.compile(r"[a-z0-9]+(?:-[a-z0-9]+)*")
TOOL_NAME_MAX = 64


def check_tool(name: str, value: object, error: type[Exception] = ValidationError) -> str:
    """Return ``value`` if it is a tool name (a lower-case slug such as ``glue-pen`` or
    ``screwdriver``), else raise ``error`` naming ``name`` and the value seen."""
    if (
        not isinstance(value, str)
        or len(value) > TOOL_NAME_MAX
        or TOOL_NAME_PATTERN.fullmatch(value) is None
    ):
        raise error(
            f"{name} must be a tool name: lower-case letters and digits joined by single "
            f"hyphens, at most {TOOL_NAME_MAX} characters (e.g. 'glue-pen', 'screwdriver'), "
            f"got {seen(value)}"
        )
    return value


def check_arm(name: str, value: str) -> str:
    if not isinstance(value, str) or value not in ARMS:
        raise ValidationError(f"{name} must be one of {list(ARMS)}, got {seen(value)}")
    return value


def other_arm(arm: str) -> str:
    return ARMS[1] if check_arm("arm", arm) == ARMS[0] else ARMS[0]


def check_schema(
    kind: str, data: dict[str, Any], supported: int | Collection[int], source: str
) -> None:
    """Raise unless ``data`` is a ``kind`` record with a ``schema_version`` we read.

    ``supported`` is one version or the collection of versions this tooluse reads.
    """
    got_kind = data.get("kind")
    if not isinstance(got_kind, str) or got_kind != kind:
        raise SchemaVersionError(
            f"{source} holds a {seen(got_kind)} record, not a {kind!r}; pass a {kind} file"
        )
    version = data.get("schema_version")
    versions = (supported,) if isinstance(supported, int) else tuple(supported)
    if isinstance(version, bool) or not isinstance(version, int) or version not in versions:
        readable = " or ".join(str(v) for v in versions)
        raise SchemaVersionError(
            f"{source} has schema_version {seen(version)}; this tooluse reads {kind} files of "
            f"schema_version {readable}: upgrade tooluse or re-export the file"
        )
