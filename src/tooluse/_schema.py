"""Names shared by every file format: arms, tools, schema versions."""

from __future__ import annotations

from collections.abc import Collection
from typing import Any

from tooluse._validate import seen
from tooluse.errors import SchemaVersionError, ValidationError

ARMS: tuple[str, str] = ("left", "right")
TOOLS: tuple[str, ...] = ("glue-pen", "drill", "tacker")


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
