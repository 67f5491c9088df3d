"""Output paths: refuse, before anything is written, a path that cannot (or must not) be written.

Every writer of tooluse (the library's ``to_parquet``/``save``/``export_*`` through
:func:`tooluse._atomic.atomic_path`, and every CLI command with ``-o``) checks its output
with :func:`check_output_path`. A refused path raises :class:`~tooluse.errors.OutputPathError`
naming the path and the fix; nothing is created or changed. The rules (docs/errors.md):

- not empty, not ``.``/``..``, no NUL byte;
- not an existing directory (unless the output is a folder, e.g. a ROS 2 bag);
- not a dangling symbolic link, and no folder on the way is a dangling link;
- its folder is a folder (not a regular file) and writable; missing folders are created;
- its name leaves room for the temporary file beside it (``NAME_MAX`` - 16 bytes);
- one of ``suffixes`` when the writer picks the format from the extension;
- not one of the command's ``inputs`` (the same file after resolving links): writing it
  would replace the user's input.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from pathlib import Path

from tooluse.errors import OutputPathError

#: Bytes a file name must leave free for the temporary name beside it
#: (``.{name}.XXXXXXXX.tmp`` in :func:`tooluse._atomic.atomic_path`).
TEMP_NAME_RESERVE = 16
_DEFAULT_NAME_MAX = 255
_DEFAULT_PATH_MAX = 4096


def _limit(folder: Path, name: str, default: int) -> int:
    try:
        value = os.pathconf(folder, name)
    except (OSError, ValueError, AttributeError):
        return default
    return int(value) if value and value > 0 else default


def _existing_ancestor(path: Path, shown: str, what: str) -> Path:
    """The nearest existing folder above ``path``; refuses a file or a dangling link on the way."""
    current = path.parent
    while True:
        if current.is_symlink() and not current.exists():
            raise OutputPathError(
                f"{what} {shown!r} cannot be created: {str(current)!r} is a symbolic link to "
                f"{os.readlink(current)!r}, which does not exist; fix the link or pass another "
                "path"
            )
        if current.exists():
            if not current.is_dir():
                raise OutputPathError(
                    f"{what} {shown!r} cannot be created: {str(current)!r} is a file, not a "
                    "folder; pass a path in a folder"
                )
            return current
        if current.parent == current:
            return current
        current = current.parent


def same_file(a: str | os.PathLike[str], b: str | os.PathLike[str]) -> bool:
    """Whether ``a`` and ``b`` name the same file (after resolving links; hard links too)."""
    try:
        if os.path.realpath(a) == os.path.realpath(b):
            return True
        return os.path.exists(a) and os.path.exists(b) and os.path.samefile(a, b)
    except (OSError, ValueError):
        return False


def check_output_path(
    path: str | os.PathLike[str],
    *,
    what: str = "output",
    inputs: Iterable[str | os.PathLike[str] | None] = (),
    suffixes: Iterable[str] | None = None,
    folder: bool = False,
) -> Path:
    """Return ``path`` as a Path if it can be written; else raise :class:`OutputPathError`.

    Args:
        what: how the message names the path ("-o", "model file", ...).
        inputs: the files the command reads; the output may not be one of them.
        suffixes: allowed extensions (lower case, with the dot), when the writer picks its
            format from the name.
        folder: the output is a folder (a ROS 2 bag): an existing folder is allowed.
    """
    try:
        text = os.fspath(path)
    except TypeError as exc:
        raise OutputPathError(f"{what} must be a path, got {type(path).__name__}") from exc
    if isinstance(text, bytes):
        text = os.fsdecode(text)
    if text.strip() in ("", "."):
        raise OutputPathError(
            f"{what} {text!r} is empty (or the current folder); pass a file name, e.g. "
            "-o model.json"
        )
    if "\0" in text:
        raise OutputPathError(f"{what} {text!r} contains a NUL byte; pass a plain file name")
    p = Path(text)
    if p.name in ("", ".", ".."):
        raise OutputPathError(f"{what} {text!r} names a folder; pass a file name inside it")
    for part in p.parts:  # before any stat: a name too long makes stat itself fail
        if len(os.fsencode(part)) > _DEFAULT_NAME_MAX:
            kind = "file" if part == p.parts[-1] else "folder"
            raise OutputPathError(
                f"{what} {_short(text)!r} has a {kind} name of {len(os.fsencode(part))} bytes; "
                f"file systems allow {_DEFAULT_NAME_MAX}: pass a shorter name"
            )
    try:
        return _check_existing(p, text, what, inputs, suffixes, folder)
    except OSError as exc:  # e.g. ELOOP, EACCES while looking at the path
        raise OutputPathError(
            f"{what} {_short(text)!r} cannot be written ({os_error_message(exc)})"
        ) from exc


def _short(text: str, limit: int = 120) -> str:
    return text if len(text) <= limit else f"{text[:limit // 2]}...{text[-limit // 2:]}"


def _check_existing(
    p: Path,
    text: str,
    what: str,
    inputs: Iterable[str | os.PathLike[str] | None],
    suffixes: Iterable[str] | None,
    folder: bool,
) -> Path:
    if p.is_symlink() and not p.exists():
        raise OutputPathError(
            f"{what} {text!r} is a symbolic link to {os.readlink(p)!r}, which does not exist; "
            "remove the link or pass another path"
        )
    if p.is_dir() and not folder:
        raise OutputPathError(
            f"{what} {text!r} is an existing folder; pass a file name inside it or another path"
        )
    if folder and p.exists() and not p.is_dir() and not p.is_file():
        raise OutputPathError(f"{what} {text!r} exists and is neither a file nor a folder")
    ancestor = _existing_ancestor(p.absolute(), text, what)
    name_max = _limit(ancestor, "PC_NAME_MAX", _DEFAULT_NAME_MAX)
    for part in p.parts[:-1]:
        if len(os.fsencode(part)) > name_max:
            raise OutputPathError(
                f"{what} {text!r} has a folder name of {len(os.fsencode(part))} bytes; the file "
                f"system allows {name_max}: pass a shorter path"
            )
    n = len(os.fsencode(p.name))
    if n + TEMP_NAME_RESERVE > name_max:
        raise OutputPathError(
            f"{what} {text!r} has a file name of {n} bytes; at most "
            f"{name_max - TEMP_NAME_RESERVE} fit (the file system allows {name_max}, and the "
            "temporary file beside it needs the rest): pass a shorter name"
        )
    path_max = _limit(ancestor, "PC_PATH_MAX", _DEFAULT_PATH_MAX)
    if len(os.fsencode(str(p.absolute()))) + TEMP_NAME_RESERVE >= path_max:
        raise OutputPathError(
            f"{what} {text!r} is too long ({len(os.fsencode(str(p.absolute())))} bytes as an "
            f"absolute path; the limit is {path_max}): pass a shorter path"
        )
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise OutputPathError(
            f"{what} {text!r} cannot be written: the folder {str(ancestor)!r} is not writable; "
            "pass a path in a folder you can write to"
        )
    for source in inputs:
        if source is None:
            continue
        if same_file(p, source):
            raise OutputPathError(
                f"{what} {text!r} is the input {os.fspath(source)!r} (the same file); writing "
                "it would replace your input: pass another output path"
            )
        _check_apart(p, source, text, what, folder)
    if suffixes is not None:
        allowed = sorted({s.lower() for s in suffixes})
        if p.suffix.lower() not in allowed:
            got = f"the extension {p.suffix!r}" if p.suffix else "no extension"
            listed = ", ".join(s for s in allowed if s)
            none = " (or none)" if "" in allowed else ""
            raise OutputPathError(
                f"{what} {text!r} has {got}; the format is chosen by the extension: use one "
                f"of {listed}{none}"
            )
    return p


#: Entries an output folder may hold and still be replaced without asking (the scan stops
#: beyond this many: a folder that large is not one of our outputs).
FOLDER_SCAN_LIMIT = 100_000


def _check_apart(p: Path, source: str | os.PathLike[str], text: str, what: str,
                 folder: bool) -> None:
    """Refuse an output inside an input folder (a dataset, a ROS 2 bag), and an output
    folder that holds an input."""
    try:
        src = Path(os.path.realpath(source))
        out = Path(os.path.realpath(p))
    except (OSError, ValueError):
        return
    shown = _short(os.fspath(source))
    if src.is_dir() and src in out.parents:
        raise OutputPathError(
            f"{what} {_short(text)!r} lies inside the input folder {shown!r}; writing it "
            "would change your input: pass an output path outside it"
        )
    if folder and out in src.parents:
        raise OutputPathError(
            f"{what} {_short(text)!r} contains the input {shown!r}; writing it would change "
            "your input: pass an output path outside the inputs"
        )


def _inside(child: Path, parent: Path) -> bool:
    """Whether resolved ``child`` is ``parent`` or lies below it."""
    return child == parent or parent in child.parents


def check_output_folder(
    path: str | os.PathLike[str],
    *,
    what: str = "-o",
    inputs: Iterable[str | os.PathLike[str] | None] = (),
    replaceable: Callable[[Path], str | None] | None = None,
    kind: str = "output folder",
) -> Path:
    """Return ``path`` as a Path if a writer may create (or replace) a whole folder there.

    The rules of :func:`check_output_path` (``folder=True``), and, because the folder is
    replaced as a whole:

    - not the current folder or a folder above it (``.``, ``..``, ``''``, its absolute path);
    - not a symbolic link, not an existing file;
    - not one of the ``inputs``, not inside one (an input folder), and no input inside it;
    - an existing folder must be empty, or one that ``replaceable`` accepts: it returns
      ``None`` for a folder this writer wrote before and may replace, else the reason why
      not (e.g. the first stray file it holds).

    Raises :class:`~tooluse.errors.OutputPathError`; nothing is created or changed.
    """
    raw = os.fspath(path) if isinstance(path, (str, os.PathLike)) else None
    if isinstance(raw, bytes):
        raw = os.fsdecode(raw)
    if raw is not None and (raw.strip() in ("", ".") or Path(raw).name in ("", ".", "..")):
        raise OutputPathError(
            f"{what} {raw!r} is the current folder or a folder above it; the {kind} is "
            "replaced as a whole: pass a new folder name, e.g. -o dataset"
        )
    p = check_output_path(path, what=what, folder=True)
    text = os.fspath(p)
    try:
        if p.is_symlink():
            raise OutputPathError(
                f"{what} {_short(text)!r} is a symbolic link; the {kind} is replaced as a "
                "whole, so pass the folder itself or a new path"
            )
        if p.exists() and not p.is_dir():
            raise OutputPathError(
                f"{what} {_short(text)!r} is an existing file, not a folder; the {kind} would "
                "replace it: pass a new folder name"
            )
        target = Path(os.path.realpath(p))
        here = Path(os.path.realpath(os.getcwd()))
        if _inside(here, target):
            raise OutputPathError(
                f"{what} {_short(text)!r} is the current folder or a folder above it; the "
                f"{kind} is replaced as a whole: pass a new folder name, e.g. -o dataset"
            )
        for source in inputs:
            if source is None:
                continue
            src = Path(os.path.realpath(source))
            shown = os.fspath(source)
            if _inside(target, src):
                how = "is" if target == src else "lies inside"
                raise OutputPathError(
                    f"{what} {_short(text)!r} {how} the input {_short(shown)!r}; writing it "
                    "would change your input: pass an output folder outside the inputs"
                )
            if _inside(src, target):
                raise OutputPathError(
                    f"{what} {_short(text)!r} contains the input {_short(shown)!r}; replacing "
                    "it would delete your input: pass an output folder outside the inputs"
                )
        if p.is_dir():
            entries = _first_entry(p)
            if entries is not None:
                why = (replaceable(p) if replaceable is not None
                       else f"it holds {entries!r}")
                if why is not None:
                    raise OutputPathError(
                        f"{what} {_short(text)!r} is an existing folder that is not empty and "
                        f"not an earlier {kind} ({why}); nothing was changed: pass a new or "
                        "empty folder, or remove it yourself"
                    )
    except OSError as exc:
        raise OutputPathError(
            f"{what} {_short(text)!r} cannot be written ({os_error_message(exc)})"
        ) from exc
    return p


def _first_entry(folder: Path) -> str | None:
    with os.scandir(folder) as it:
        for entry in it:
            return entry.name
    return None


def folder_entries(folder: Path, limit: int = FOLDER_SCAN_LIMIT) -> list[str] | None:
    """Every file below ``folder`` as a relative POSIX path (folders end in ``/``), sorted;
    ``None`` if there are more than ``limit`` entries or a link among them."""
    out: list[str] = []
    stack = [folder]
    while stack:
        current = stack.pop()
        with os.scandir(current) as it:
            for entry in it:
                if len(out) >= limit or entry.is_symlink():
                    return None
                rel = Path(entry.path).relative_to(folder).as_posix()
                if entry.is_dir(follow_symlinks=False):
                    out.append(rel + "/")
                    stack.append(Path(entry.path))
                else:
                    out.append(rel)
    return sorted(out)


def input_path(path: object, what: str = "input") -> Path:
    """``path`` (a str or os.PathLike) as a Path, else a ValidationError (not a TypeError)."""
    from tooluse.errors import ValidationError

    if isinstance(path, Path):
        return path
    try:
        text = os.fspath(path)  # type: ignore[call-overload]
    except TypeError as exc:
        raise ValidationError(
            f"{what} must be a path (str or os.PathLike), got {type(path).__name__}"
        ) from exc
    p = Path(os.fsdecode(text) if isinstance(text, bytes) else text)
    long = [part for part in p.parts if len(os.fsencode(part)) > _DEFAULT_NAME_MAX]
    if long or "\0" in str(p):
        from tooluse.errors import FileFormatError

        why = (f"a name of {len(os.fsencode(long[0]))} bytes (file systems allow "
               f"{_DEFAULT_NAME_MAX})" if long else "a NUL byte")
        raise FileFormatError(f"{what} {_short(str(p))!r} does not exist: its path has {why}")
    return p


def os_error_message(exc: OSError) -> str:
    """One line for an :class:`OSError` on a user path: what failed, on which path, the fix."""
    reason = exc.strerror or str(exc) or type(exc).__name__
    paths = [p for p in (exc.filename, exc.filename2) if p is not None]
    where = " -> ".join(repr(os.fsdecode(p)) if isinstance(p, bytes) else repr(str(p))
                        for p in paths)
    hint = {
        "FileNotFoundError": "check the path",
        "FileExistsError": "pass another path",
        "IsADirectoryError": "pass a file, not a folder",
        "NotADirectoryError": "a part of the path is a file, not a folder",
        "PermissionError": "check the permissions, or pass a path you can access",
    }.get(type(exc).__name__, "check the path and the disk")
    text = f"{reason}: {where}" if where else reason
    return " ".join(f"{text}; {hint}".split())


__all__ = [
    "FOLDER_SCAN_LIMIT",
    "TEMP_NAME_RESERVE",
    "check_output_folder",
    "check_output_path",
    "folder_entries",
    "input_path",
    "os_error_message",
    "same_file",
]
