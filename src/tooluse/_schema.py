"""Names shared by every file format: arms, tools, schema versions."""

from __future__ import annotations

from collections.abc import Collection
from typing import Any

from tooluse.errors import SchemaVersionError, ValidationError

ARMS: tuple[str, str] = ("left", "right")
TOOLS: tuple[str, ...] = ("glue-pen", "drill", "tacker")


def check_arm(name: str, value: str) -> str:
    if value not in ARMS:
        raise ValidationError(f"{name} must be one of {list(ARMS)}, got {value!r}")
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
    if got_kind != kind:
        raise SchemaVersionError(
            f"{source} holds a {got_kind!r} record, not a {kind!r}; pass a {kind} file"
        )
    version = data.get("schema_version")
    versions = (supported,) if isinstance(supported, int) else tuple(supported)
    if version not in versions:
        readable = " or ".join(str(v) for v in versions)
        raise SchemaVersionError(
            f"{source} has schema_version {version!r}; this tooluse reads {kind} files of "
            f"schema_version {readable}: upgrade tooluse or re-export the file"
        )
