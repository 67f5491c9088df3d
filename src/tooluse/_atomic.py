"""Atomic file writes: a failure leaves the old file (or nothing), never half a file."""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path

from tooluse._paths import check_output_folder, check_output_path, os_error_message, same_file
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
            shutil.rmtree(tmp, ignore_errors=True)
        else:
            tmp.unlink(missing_ok=True)
        raise


@contextlib.contextmanager
def atomic_folder(
    path: str | os.PathLike[str],
    *,
    what: str,
    kind: str,
    replaceable: Callable[[Path], str | None] | None = None,
    inputs: Iterable[str | os.PathLike[str] | None] = (),
) -> Iterator[Path]:
    """Yield a path (in a hidden folder beside ``path``) where a writer makes a whole
    folder; on success it replaces ``path`` (:func:`swap_in_folder`), on any failure it is
    removed and ``path`` is as it was.

    ``path`` is checked first, and again just before the swap (it may have changed while the
    writer wrote), with :func:`tooluse._paths.check_output_folder` (``what``, ``kind``,
    ``replaceable``, ``inputs``)."""
    target = check_output_folder(path, what=what, inputs=inputs, replaceable=replaceable,
                                 kind=kind)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        holder = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
    except OSError as exc:
        raise OutputPathError(
            f"{what} {str(target)!r} cannot be written ({os_error_message(exc)})"
        ) from exc
    try:
        inner = holder / target.name
        yield inner
        check_output_folder(target, what=what, inputs=inputs, replaceable=replaceable,
                            kind=kind)
        swap_in_folder(inner, target)
    finally:
        shutil.rmtree(holder, ignore_errors=True)


def swap_in_folder(new: Path, target: Path) -> None:
    """Move the finished folder ``new`` to ``target`` (both in one folder).

    An existing ``target`` is first moved aside (renamed, not copied) and removed only once
    ``new`` is in place; if moving ``new`` in fails, the old ``target`` is put back, so at
    every moment ``target`` is either the old folder or the whole new one.
    """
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


# ------------------------------------------------------------------ several outputs at once
def _inside(child: str, folder: str) -> bool:
    try:
        return os.path.commonpath([child, folder]) == folder
    except ValueError:  # different drives, relative and absolute mixed
        return False


def check_outputs(
    paths: Sequence[str | os.PathLike[str]],
    *,
    what: str = "output",
    inputs: Iterable[str | os.PathLike[str] | None] = (),
    folders: Iterable[str | os.PathLike[str]] = (),
) -> list[Path]:
    """Check every output of one command before any work: each with
    :func:`~tooluse._paths.check_output_path` against every input (``folders``: the outputs
    a writer makes as a folder, e.g. a ROS 2 bag, for which an existing folder is allowed),
    no two outputs the same, and no input inside a folder output (replacing it would delete
    the input). Returns the outputs as Paths; raises :class:`OutputPathError`."""
    sources = [s for s in inputs if s is not None]
    folder_set = {os.path.abspath(os.fspath(f)) for f in folders}
    out: list[Path] = []
    for path in paths:
        try:
            is_folder = os.path.abspath(os.fspath(path)) in folder_set
        except TypeError:
            is_folder = False  # check_output_path names the wrong type
        p = check_output_path(path, what=what, inputs=sources, folder=is_folder)
        for earlier in out:
            if same_file(p, earlier):
                raise OutputPathError(
                    f"{what} {str(p)!r} and {str(earlier)!r} are the same file; one command "
                    "cannot write both: pass another output path")
        if is_folder and p.is_dir():
            real = os.path.realpath(p)
            for source in sources:
                if _inside(os.path.realpath(source), real):
                    raise OutputPathError(
                        f"{what} {str(p)!r} contains the input {os.fspath(source)!r}; "
                        "replacing the folder would delete your input: pass another output "
                        "path")
        out.append(p)
    return out


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        with contextlib.suppress(FileNotFoundError):
            path.unlink()


@contextlib.contextmanager
def atomic_outputs(
    paths: Sequence[str | os.PathLike[str]],
    *,
    what: str = "output",
    inputs: Iterable[str | os.PathLike[str] | None] = (),
    folders: Iterable[str | os.PathLike[str]] = (),
) -> Iterator[list[Path]]:
    """All outputs of one command succeed together, or none is changed.

    Every output is checked first (:func:`check_outputs`); then a temporary path beside each
    is yielded, in order (``<folder>/.<name[:16]>.XXXXXXXX.tmp/<name>``: the writer sees the final
    name, as a ROS 2 bag, whose storage file is named after its folder, needs). When the
    block ends without an exception, the temporaries are committed: each existing target is
    moved aside into its temporary folder, the new one renamed in; if any rename fails,
    the new ones are removed and the old ones restored, and :class:`OutputPathError` says
    so. On an exception (KeyboardInterrupt too) in the block, the temporaries are removed
    and every target is as it was. A temporary path the block did not write is an error
    (nothing is committed)::

        with atomic_outputs([bag, left_yaml], inputs=[plan_file], folders=[bag]) as (b, y):
            write_bag(b)
            y.write_text(...)
    """
    targets = check_outputs(paths, what=what, inputs=inputs, folders=folders)
    holders: list[Path] = []
    created: list[Path] = []  # folders made for the outputs: removed again on failure
    done = False
    try:
        for target in targets:
            try:
                missing = [a for a in [target.parent, *target.parent.parents]
                           if not os.path.lexists(a)]
                target.parent.mkdir(parents=True, exist_ok=True)
                created += reversed(missing)
                holders.append(Path(tempfile.mkdtemp(prefix=f".{target.name[:16]}.",
                                                     suffix=".tmp", dir=target.parent)))
            except OSError as exc:
                raise OutputPathError(
                    f"{what} {str(target)!r} cannot be written ({os_error_message(exc)})"
                ) from exc
        temps = [h / t.name for h, t in zip(holders, targets, strict=True)]
        yield temps
        for target, tmp in zip(targets, temps, strict=True):
            if not os.path.lexists(tmp):
                raise OutputPathError(
                    f"{what} {str(target)!r} was not written (nothing was changed)")
        _commit(targets, temps, holders, what)
        done = True
        for holder in holders:  # the previous outputs, now replaced
            shutil.rmtree(holder, ignore_errors=True)
    finally:
        for holder in holders:
            if not os.path.lexists(holder / ".previous"):  # never drop an unrestored backup
                shutil.rmtree(holder, ignore_errors=True)
        if not done:
            for folder in reversed(created):  # deepest first; only if still empty
                with contextlib.suppress(OSError):
                    folder.rmdir()


def _commit(targets: list[Path], temps: list[Path], holders: list[Path], what: str) -> None:
    """Move the old targets aside and the new ones in; on any failure put everything back."""
    moved: list[tuple[Path, Path | None]] = []  # (target, its backup or None) committed so far
    current = targets[0]
    try:
        for target, tmp, holder in zip(targets, temps, holders, strict=True):
            current = target
            backup: Path | None = None
            if os.path.lexists(target):
                backup = holder / ".previous"
                os.replace(target, backup)
            moved.append((target, backup))
            os.replace(tmp, target)
    except BaseException as exc:
        lost = _restore(moved)
        if isinstance(exc, OSError):
            done = "nothing was changed" if not lost else (
                f"the previous {', '.join(repr(str(p)) for p in lost)} could not be put back: "
                "it is kept as .previous in the .tmp folder beside it")
            raise OutputPathError(
                f"{what} {str(current)!r} cannot be written ({os_error_message(exc)}); "
                f"{done}") from exc
        raise


def _restore(moved: list[tuple[Path, Path | None]]) -> list[Path]:
    """Undo the commits in reverse; the targets whose backup could not be put back."""
    lost: list[Path] = []
    for target, backup in reversed(moved):
        try:
            if os.path.lexists(target) and (backup is None or os.path.lexists(backup)):
                _remove(target)
            if backup is not None and os.path.lexists(backup):
                os.replace(backup, target)
        except OSError:
            lost.append(target)
    return lost
