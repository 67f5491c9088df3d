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
from tooluse._paths import input_path, os_error_message
from tooluse._textfile import check_path, parse_json, read_json
from tooluse._validate import seen
from tooluse.errors import FileFormatError, ToolUseError, ValidationError

#: The file kinds ``tooluse view`` shows, in the order they are documented.
KINDS = ("demonstration", "plan", "episode", "model")
#: Most files one recording shows.
MAX_FILES = 1000


@dataclass(frozen=True)
class Source:
    """One thing to show: its kind, the loaded object and the entity root it is logged under."""

    kind: str  #: one of :data:`KINDS`
    obj: Any  #: Demonstration, Plan, Episode or ToolUseModel
    name: str  #: file stem (or given name), unique within a recording
    path: Path | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.kind, str) or self.kind not in KINDS:
            raise ValidationError(f"Source.kind must be one of {list(KINDS)}, got "
                                  f"{seen(self.kind)}")
        if not isinstance(self.name, str) or clean_name(self.name) != self.name:
            raise ValidationError(
                f"Source.name must be letters, digits, '-' and '_' (one entity path part), "
                f"got {seen(self.name)}; clean_name() makes one")
        if self.path is not None and not isinstance(self.path, str | os.PathLike):
            raise ValidationError(f"Source.path must be a path or None, got {seen(self.path)}")

    @property
    def root(self) -> str:
        """Entity path root: ``/<kind>/<name>``."""
        return f"/{self.kind}/{self.name}"


def _parquet_kind(path: Path) -> str | None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        meta = pq.read_schema(path).metadata or {}
    except (pa.ArrowException, OSError, ValueError) as exc:
        raise FileFormatError(
            f"{str(path)!r} is not a readable Parquet file ({_one_line(exc)}); is it "
            "truncated, or another kind of file?"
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
    try:
        is_dir, exists, is_file = p.is_dir(), p.exists(), p.is_file()
    except OSError as exc:  # a path too long, a loop of links
        raise FileFormatError(f"file {str(p)!r} cannot be read ({os_error_message(exc)})"
                              ) from exc
    if is_dir:
        raise FileFormatError(
            f"{str(p)!r} is a directory; pass the files to show (e.g. "
            f"{str(p / '*.episode.parquet')!r})"
        )
    if not exists:
        raise FileFormatError(f"file {str(p)!r} does not exist")
    if not is_file:
        raise FileFormatError(f"{str(p)!r} is not a regular file; pass a .parquet or .json "
                              "file")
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


def _one_line(exc: BaseException, limit: int = 200) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= limit else text[: limit - 3] + "..."


def load_object(kind: str, path: str | os.PathLike[str]) -> Any:
    """Load ``path`` as a ``kind`` object (the library's own readers); a file that is not
    what it claims is a :class:`FileFormatError` naming it."""
    if not isinstance(kind, str) or kind not in KINDS:
        raise FileFormatError(f"unknown kind {kind!r}; tooluse view shows {list(KINDS)}")
    p = input_path(path, f"{kind} file")
    import pyarrow as pa

    try:
        obj = _load(kind, p)
        if kind == "episode":
            _check_episode(obj, p)
        return obj
    except ToolUseError:
        raise
    except (OSError, ValueError, KeyError, IndexError, TypeError, AttributeError,
            RecursionError, pa.ArrowException) as exc:  # the readers' gaps: the file is bad
        raise FileFormatError(
            f"{str(p)!r} cannot be read as a {kind} ({type(exc).__name__}: {_one_line(exc)}); "
            "is it truncated, or written by another program?") from exc


def _check_episode(ep: Any, path: Path) -> None:
    """What the viewer needs of an episode (the reader takes more): both arms' signals,
    finite numbers, increasing times, unit-able quaternions, both neutral poses."""
    import numpy as np

    def bad(what: str) -> FileFormatError:
        return FileFormatError(f"{str(path)!r} is not a usable episode: {what}; was it "
                               "written by tooluse sim run?")

    t = np.asarray(ep.times, dtype=np.float64)
    n = len(t)
    if n == 0 or t.ndim != 1:
        raise bad("it has no samples")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise bad("its times are not finite and increasing")
    per_arm = {"ee_positions": 3, "ee_quaternions": 4, "joint_positions": 7,
               "gripper_opening": 0, "gripper_command": 0}
    arrays: list[tuple[str, Any, int]] = []
    for name, width in per_arm.items():
        values = getattr(ep, name)
        for arm in ("left", "right"):
            if not isinstance(values, dict) or arm not in values:
                raise bad(f"{name} has no {arm} arm")
            arrays.append((f"{name}[{arm}]", values[arm], width))
    targets = (ep.target_positions, ep.target_quaternions)
    if any(not isinstance(x, dict) or set(x) not in (set(), {"left", "right"})
           for x in targets) or set(targets[0]) != set(targets[1]):
        raise bad("its commanded targets (positions and orientations) are not there for "
                  "both arms")
    for arm in targets[0]:
        arrays += [(f"target_positions[{arm}]", targets[0][arm], 3),
                   (f"target_quaternions[{arm}]", targets[1][arm], 4)]
    arrays += [("button_travel", ep.button_travel, 0), ("tool_slip", ep.tool_slip, 0),
               ("tip_positions", ep.tip_positions, 3), ("tip_quaternions", ep.tip_quaternions, 4),
               ("step_index", ep.step_index, 0)]
    for name, value, width in arrays:
        a = np.asarray(value)
        shape = (n, width) if width else (n,)
        if a.shape != shape or a.dtype.kind not in "iuf" or not np.all(np.isfinite(a)):
            raise bad(f"{name} is not {n} rows of {width or 1} finite number(s)")
        if "quaternions" in name and np.any(np.linalg.norm(a, axis=1) < 1e-6):
            raise bad(f"{name} has a zero quaternion")
    if not isinstance(ep.neutral, dict) or any(arm not in ep.neutral for arm in ("left", "right")):
        raise bad("its neutral poses do not name both arms")


def _load(kind: str, path: Path) -> Any:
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


def source_class(kind: str) -> type:
    """The class a source of ``kind`` holds (Demonstration, Plan, Episode, ToolUseModel)."""
    if kind == "demonstration":
        from tooluse.demo import Demonstration

        return Demonstration
    if kind == "plan":
        from tooluse.plan import Plan

        return Plan
    if kind == "episode":
        from tooluse.sim.episode import Episode

        return Episode
    from tooluse.model import ToolUseModel

    return ToolUseModel


def check_source(source: Source) -> Source:
    """``source`` if its object is what its kind says, else a ValidationError."""
    kind = source_class(source.kind)
    if not isinstance(source.obj, kind):
        raise ValidationError(
            f"Source {source.name!r} of kind {source.kind!r} must hold a {kind.__name__}, got "
            f"{type(source.obj).__name__}; load files with load_sources")
    return source


def clean_name(name: str) -> str:
    """A name usable as one entity path part (letters, digits, ``-``, ``_``)."""
    if not isinstance(name, str):
        raise ValidationError(f"name must be a string, got {seen(name)}")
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
    if isinstance(wanted, str | bytes) or not isinstance(wanted, Sequence) or not all(
            isinstance(w, tuple) and len(w) == 2 and all(isinstance(x, str) for x in w)
            for w in wanted):
        raise ValidationError(f"wanted must be a list of (kind, name) string pairs, got "
                              f"{seen(wanted)}")
    counts: dict[tuple[str, str], int] = {}
    taken = set(wanted)
    out = []
    for kind, name in wanted:
        key = (kind, name)
        counts[key] = counts.get(key, 0) + 1
        if counts[key] == 1:
            out.append(name)
            continue
        k = counts[key]
        while (kind, f"{name}_{k}") in taken:  # a file already named like the repeat
            k += 1
        taken.add((kind, f"{name}_{k}"))
        out.append(f"{name}_{k}")
    return out


def load_sources(paths: Sequence[str | os.PathLike[str]]) -> list[Source]:
    """Load every file (kinds detected); names are file stems, made unique per kind."""
    if isinstance(paths, str | bytes | os.PathLike) or not isinstance(paths, Sequence):
        raise ValidationError(f"paths must be a list of files, got {seen(paths)}; pass "
                              "[path, ...]")
    if not paths:
        raise FileFormatError("no file given; pass demonstrations, plans, episodes or models")
    if len(paths) > MAX_FILES:
        raise ValidationError(f"{len(paths)} files given, more than the limit of {MAX_FILES} "
                              "in one recording; show fewer at a time")
    loaded = [(detect_kind(p), Path(p)) for p in paths]
    names = unique_names([(k, _stem(p)) for k, p in loaded])
    return [
        Source(kind, load_object(kind, p), name, p)
        for (kind, p), name in zip(loaded, names, strict=True)
    ]


__all__ = [
    "KINDS",
    "MAX_FILES",
    "Source",
    "check_source",
    "clean_name",
    "detect_kind",
    "load_object",
    "load_sources",
    "source_class",
    "unique_names",
]
