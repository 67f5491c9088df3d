"""Reading the fields of a saved file (model JSON, plan header): checked, with their path.

A file reader walks the decoded JSON with a :class:`Fields` and gets each value checked
(type, shape, finiteness, range) by the validation layer (:mod:`tooluse._validate`); a
bad value raises :class:`~tooluse.errors.FileFormatError` naming the file, the field path
(``segments[2].dmp.position.learned.weights``), what was seen and the fix. JSON text is
decoded by :func:`loads`, which turns every way ``json`` fails (bad syntax, nesting too
deep, integers of thousands of digits, invalid UTF-8) into a FileFormatError.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Collection, Mapping, Sequence
from typing import Any, NoReturn, TypeVar

import numpy as np

from tooluse._schema import TOOL_NAME_MAX, TOOL_NAME_PATTERN
from tooluse._validate import MAX_MAGNITUDE, as_array, as_float, as_int, seen
from tooluse.errors import FileFormatError, ToolUseError, ValidationError
from tooluse.frames import QUATERNION_NORM_TOLERANCE, FloatArray, Pose

T = TypeVar("T")
#: Longest JSON text read (bytes): far above any model or plan header.
MAX_JSON_CHARS = 256 * 1024 * 1024


def loads(text: str | bytes, source: str, fix: str = "is it truncated or corrupt?") -> Any:
    """``json.loads`` whose failures are all a one-line :class:`FileFormatError`."""
    if len(text) > MAX_JSON_CHARS:
        raise FileFormatError(f"{source} holds {len(text)} bytes of JSON, more than "
                              f"{MAX_JSON_CHARS}; {fix}")
    try:
        return json.loads(text)
    except RecursionError as exc:
        raise FileFormatError(f"{source} is nested too deeply to be a tooluse file; {fix}") \
            from exc
    except ValueError as exc:  # JSONDecodeError, UnicodeDecodeError, int digits limit
        reason = " ".join(str(exc).split())[:200]
        raise FileFormatError(f"{source} is not valid JSON ({reason}); {fix}") from exc


class Fields:
    """Checked access to the fields of a decoded file; errors name ``source`` and the path."""

    def __init__(self, source: str, fix: str) -> None:
        self.source = source
        self.fix = fix

    def fail(self, path: str, message: str) -> NoReturn:
        raise FileFormatError(f"{self.source}: {path} {message}; {self.fix}")

    def wrap(self, path: str, check: Callable[[], T]) -> T:
        """Run ``check``; an error it raises names the file and ``path`` (a ToolUseError
        keeps its class, a ValueError/TypeError/KeyError becomes a FileFormatError)."""
        try:
            return check()
        except ToolUseError as exc:  # keep its class (ModelError, ...), add where it is
            text = " ".join(str(exc).split())
            if text.startswith(self.source):
                raise
            try:
                again = type(exc)(f"{self.source}: {path}: {text}")
            except TypeError:  # an error class with another constructor
                raise exc from None
            raise again from exc
        except (ValueError, TypeError, KeyError, IndexError) as exc:
            reason = " ".join(str(exc).split()) or type(exc).__name__
            raise FileFormatError(f"{self.source}: {path}: {reason}; {self.fix}") from exc

    def _check(self, check: Callable[[], T]) -> T:
        """Run a :mod:`tooluse._validate` check named by the field path: a FileFormatError."""
        try:
            return check()
        except ValidationError as exc:
            raise FileFormatError(f"{self.source}: {' '.join(str(exc).split())}; {self.fix}") \
                from exc

    # -- containers
    def mapping(self, path: str, value: object) -> Mapping[str, Any]:
        if not isinstance(value, Mapping):
            self.fail(path, f"must be an object (a JSON {{...}}), got {seen(value)}")
        return value

    def sequence(self, path: str, value: object, *, min_len: int = 0,
                 max_len: int | None = None) -> Sequence[Any]:
        if not isinstance(value, list | tuple):
            self.fail(path, f"must be a list, got {seen(value)}")
        if len(value) < min_len:
            self.fail(path, f"must have at least {min_len} item(s), got {len(value)}")
        if max_len is not None and len(value) > max_len:
            self.fail(path, f"must have at most {max_len} items, got {len(value)}")
        return value

    def get(self, path: str, data: Mapping[str, Any], key: str, default: Any = ...) -> Any:
        if key in data:
            return data[key]
        if default is ...:
            self.fail(f"{path}.{key}" if path else key, "is missing")
        return default

    # -- scalars
    def string(self, path: str, value: object, choices: Collection[str] | None = None) -> str:
        if not isinstance(value, str):
            self.fail(path, f"must be a string, got {seen(value)}")
        if choices is not None and value not in choices:
            self.fail(path, f"must be one of {list(choices)}, got {seen(value)}")
        return value

    def tool(self, path: str, value: object) -> str:
        """A tool name: any lower-case slug (``glue-pen``, ``screwdriver``)."""
        name = self.string(path, value)
        if TOOL_NAME_PATTERN.fullmatch(name) is None or len(name) > TOOL_NAME_MAX:
            self.fail(path, f"must be a tool name (lower-case letters and digits joined by "
                            f"single hyphens, at most {TOOL_NAME_MAX} characters), got "
                            f"{seen(name)}")
        return name

    def number(self, path: str, value: object, **limits: Any) -> float:
        return self._check(lambda: as_float(path, value, **limits))

    def integer(self, path: str, value: object, **limits: Any) -> int:
        return self._check(lambda: as_int(path, value, **limits))

    def array(self, path: str, value: object, shape: tuple[int | None, ...],
              max_abs: float | None = MAX_MAGNITUDE) -> FloatArray:
        return self._check(lambda: as_array(path, value, shape, max_abs=max_abs))

    def quaternion(self, path: str, value: object) -> FloatArray:
        q = self.array(path, value, (4,))
        norm = float(np.linalg.norm(q))
        if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
            self.fail(path, f"must be a unit quaternion [x, y, z, w], got norm {norm:.6g}")
        return q

    def pose(self, path: str, value: object) -> Pose:
        d = self.mapping(path, value)
        position = self.array(f"{path}.position", self.get(path, d, "position"), (3,))
        quaternion = self.quaternion(f"{path}.quaternion_xyzw",
                                     self.get(path, d, "quaternion_xyzw"))
        return self.wrap(path, lambda: Pose(position, quaternion))


__all__ = ["MAX_JSON_CHARS", "Fields", "loads"]
