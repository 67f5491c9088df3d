"""What ``tooluse view`` can show: files recognised by their tooluse header.

A *source* is one loaded file: a demonstration, a plan or an episode (Parquet files whose
``tooluse`` metadata names their ``kind``) or a model (JSON with ``"kind": "model"``).
Experiment artifacts (``<run>.plan.parquet``, ``<run>.episode.parquet``) and the
experiment's ``demos/<tool>.parquet`` are such files. Anything else is a clear error.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tooluse._fields import MAX_JSON_CHARS
from tooluse._textfile import check_path, parse_json, read_json
from tooluse.errors import FileFormatError

#: The file kinds ``tooluse view`` shows, in the order they are documented.
KINDS = ("demonstration", "plan", "episode", "model")


@dataclass(frozen=True)
class Source:
    """One thing to show: its kind, the loaded object and the entity root it is logged under."""

    kind: str  #: one of :data:`KINDS`
    obj: Any  #: Demonstration, Plan, Episode or ToolUseModel
    name: str  #: file stem (or given name), unique within a recording
    path: Path | None = None

    @property
    def root(self) -> str:
        """Entity path root: ``/<kind>/<name>``."""
        return f"/{self.kind}/{self.name}"


def _parquet_kind(path: Path) -> str | None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        meta = pq.read_schema(path).metadata or {}
    except (pa.ArrowException, OSError) as exc:
        raise FileFormatError(
            f"{str(path)!r} is not a readable Parquet file ({exc}); is it truncated?"
        ) from exc
    raw = meta.get(b"tooluse")
    if raw is None:
        return None
    header = parse_json(bytes(raw), f"the tooluse metadata of {str(path)!r}", allow_nan=True)
    kind = header.get("kind") if isinstance(header, dict) else None
    return str(kind) if kind is not None else None


def detect_kind(path: str | os.PathLike[str]) -> str:
    """The kind of a tooluse file (one of :data:`KINDS`), or :class:`FileFormatError`."""
    p = check_path(path, "file to show")
    if p.is_dir():
        raise FileFormatError(
            f"{str(p)!r} is a directory; pass the files to show (e.g. "
            f"{str(p / '*.episode.parquet')!r})"
        )
    if not p.is_file():
        raise FileFormatError(f"file {str(p)!r} does not exist")
    suffix = p.suffix.lower()
    kind: str | None
    if suffix == ".json":
        data = read_json(p, "file to show", allow_nan=True, limit=MAX_JSON_CHARS)
        kind = str(data.get("kind")) if isinstance(data, dict) and "kind" in data else None
    elif suffix == ".parquet":
        kind = _parquet_kind(p)
    else:
        raise FileFormatError(
            f"{str(p)!r} is not a file tooluse view shows: expected a demonstration, plan or "
            f"episode (.parquet) or a model (.json), got suffix {suffix or '(none)'!r}; "
            "write CSV demonstrations as Parquet first (Demonstration.from_csv(...).to_parquet)"
        )
    if kind not in KINDS:
        found = "no tooluse header" if kind is None else f"kind {kind!r}"
        raise FileFormatError(
            f"{str(p)!r} has {found}; tooluse view shows {list(KINDS)} files "
            "(experiment results tables are not shown; pass the run's .plan/.episode files)"
        )
    return kind


def load_object(kind: str, path: str | os.PathLike[str]) -> Any:
    """Load ``path`` as a ``kind`` object (the library's own readers)."""
    if kind == "demonstration":
        from tooluse.demo import Demonstration

        return Demonstration.from_parquet(path)
    if kind == "plan":
        from tooluse.plan import Plan

        return Plan.from_parquet(path)
    if kind == "episode":
        from tooluse.sim.episode import Episode

        return Episode.from_parquet(path)
    if kind == "model":
        from tooluse.model import ToolUseModel

        return ToolUseModel.load(path)
    raise FileFormatError(f"unknown kind {kind!r}; tooluse view shows {list(KINDS)}")


def clean_name(name: str) -> str:
    """A name usable as one entity path part (letters, digits, ``-``, ``_``)."""
    out = re.sub(r"[^A-Za-z0-9_-]+", "_", name).strip("_")
    return out or "file"


def _stem(path: Path) -> str:
    name = path.name
    for suffix in (".parquet", ".json"):
        if name.lower().endswith(suffix):
            name = name[: -len(suffix)]
    for kind_suffix in (".plan", ".episode", ".demo", ".model"):
        if name.endswith(kind_suffix):
            name = name[: -len(kind_suffix)]
    return clean_name(name)


def unique_names(wanted: Sequence[tuple[str, str]]) -> list[str]:
    """Names made unique per kind: ``(kind, name)`` pairs; repeats get ``_2``, ``_3``."""
    seen: dict[tuple[str, str], int] = {}
    out = []
    for kind, name in wanted:
        key = (kind, name)
        seen[key] = seen.get(key, 0) + 1
        out.append(name if seen[key] == 1 else f"{name}_{seen[key]}")
    return out


def load_sources(paths: Sequence[str | os.PathLike[str]]) -> list[Source]:
    """Load every file (kinds detected); names are file stems, made unique per kind."""
    if not paths:
        raise FileFormatError("no file given; pass demonstrations, plans, episodes or models")
    loaded = [(detect_kind(p), Path(p)) for p in paths]
    names = unique_names([(k, _stem(p)) for k, p in loaded])
    return [
        Source(kind, load_object(kind, p), name, p)
        for (kind, p), name in zip(loaded, names, strict=True)
    ]


__all__ = ["KINDS", "Source", "clean_name", "detect_kind", "load_object", "load_sources",
           "unique_names"]
