"""Atomic file writes: a failure leaves the old file (or nothing), never half a file."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from tooluse._paths import check_output_path, os_error_message
from tooluse.errors import OutputPathError


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it replaces ``path`` atomically.

    ``path`` is checked first (:func:`tooluse._paths.check_output_path`): a folder, a
    dangling link, a path under a file, an unwritable folder or a name too long raise
    :class:`~tooluse.errors.OutputPathError` before anything is created.

    Use it for writers that want a file name (pyarrow, rosbags, imageio)::

        with atomic_path("demo.parquet") as tmp:
            pq.write_table(table, tmp)
    """
    target = check_output_path(path, what="output file")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp",
                                        dir=target.parent)
    except OSError as exc:  # nothing was written: the path is the user's to fix
        raise OutputPathError(
            f"output file {str(target)!r} cannot be written ({os_error_message(exc)})"
        ) from exc
    os.close(fd)
    tmp = Path(tmp_name)
    tmp.unlink()  # writers that refuse to overwrite (rosbags) get a fresh name
    try:
        yield tmp
        if tmp.is_dir():
            swap_in_folder(tmp, target)
        else:
            os.replace(tmp, target)
    except BaseException:
        if tmp.is_dir():
            import shutil

            shutil.rmtree(tmp, ignore_errors=True)
        else:
            tmp.unlink(missing_ok=True)
        raise


def swap_in_folder(new: Path, target: Path) -> None:
    """Move the finished folder ``new`` to ``target`` (both in one folder).

    An existing ``target`` is first moved aside (renamed, not copied) and removed only once
    ``new`` is in place; if moving ``new`` in fails, the old ``target`` is put back, so at
    every moment ``target`` is either the old folder or the whole new one.
    """
    import shutil

    if not target.exists() and not target.is_symlink():
        new.rename(target)
        return
    holder = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old",
                                   dir=target.parent))
    backup = holder / "old"
    try:
        target.rename(backup)
    except BaseException:
        holder.rmdir()
        raise
    try:
        new.rename(target)
    except BaseException:
        backup.rename(target)  # should this fail too, the old folder stays in ``holder``
        holder.rmdir()
        raise
    shutil.rmtree(holder, ignore_errors=True)


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
