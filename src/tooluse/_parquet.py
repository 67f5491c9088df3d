"""Parquet files with a tooluse header: one row per sample, JSON metadata under ``tooluse``.

Demonstrations, plans and episodes share this layout; this module is the one place that
writes it (atomically) and reads it back with clear errors.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tooluse._atomic import atomic_path
from tooluse._schema import check_schema
from tooluse.errors import FileFormatError

METADATA_KEY = b"tooluse"


def write_columns(
    path: str | os.PathLike[str], columns: Mapping[str, ArrayLike], header: Mapping[str, Any]
) -> Path:
    """Write ``columns`` (equal-length 1-D arrays) with ``header`` as JSON metadata."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.table({name: np.asarray(values) for name, values in columns.items()})
    table = table.replace_schema_metadata({METADATA_KEY: json.dumps(dict(header))})
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)
    return Path(path)


def read_columns(
    path: str | os.PathLike[str],
    kind: str,
    version: int,
    *,
    required: tuple[str, ...] = (),
    not_ours_hint: str = "",
) -> tuple[dict[str, Any], dict[str, NDArray[Any]]]:
    """Read a ``kind`` file of ``schema_version`` ``version``: (header, columns).

    Raises :class:`FileFormatError` for a missing, unreadable or foreign file, corrupt
    metadata or missing ``required`` header keys, and
    :class:`~tooluse.errors.SchemaVersionError` for another kind or version.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    p = Path(path)
    if p.is_dir():
        raise FileFormatError(f"{kind} file {str(p)!r} is a folder; pass a {kind} .parquet file")
    if not p.is_file():
        raise FileFormatError(f"{kind} file {str(p)!r} does not exist")
    try:
        table = pq.read_table(p)
    except (pa.ArrowException, OSError) as exc:
        reason = " ".join(str(exc).split())[:300]  # pyarrow's messages span lines
        raise FileFormatError(
            f"{str(p)!r} is not a readable Parquet file ({reason}); is it truncated?"
        ) from exc
    raw = (table.schema.metadata or {}).get(METADATA_KEY)
    if raw is None:
        hint = f" ({not_ours_hint})" if not_ours_hint else ""
        raise FileFormatError(
            f"{str(p)!r} has no tooluse metadata; it is not a tooluse {kind} file{hint}"
        )
    try:
        header = json.loads(raw)
    except (ValueError, RecursionError) as exc:  # bad JSON or UTF-8, too deep, huge ints
        reason = " ".join(str(exc).split())[:200] or type(exc).__name__
        raise FileFormatError(f"{str(p)!r} has corrupt tooluse metadata ({reason})") from exc
    if not isinstance(header, dict):
        raise FileFormatError(f"{str(p)!r} has corrupt tooluse metadata (not an object)")
    check_schema(kind, header, version, repr(str(p)))
    missing = [k for k in required if k not in header]
    if missing:
        raise FileFormatError(f"{str(p)!r} metadata lacks {missing}; write the file again")
    columns = {name: table.column(name).to_numpy() for name in table.column_names}
    return header, columns


def float_column(path: Path, kind: str, name: str, values: object, *,
                 finite: bool = False) -> NDArray[np.float64]:
    """A column of a ``kind`` file as float64, else a FileFormatError naming the column and
    what it holds; ``finite``: a NaN or inf is an error too (else the caller checks)."""
    arr = np.asarray(values)
    if arr.ndim != 1 or arr.dtype.kind not in "iuf":
        kinds = sorted({type(v).__name__ for v in arr.ravel()[:100]}) if arr.dtype.kind == "O" \
            else [str(arr.dtype)]
        raise FileFormatError(
            f"{str(path)!r}: {kind} column {name!r} holds {', '.join(kinds)} values (shape "
            f"{arr.shape}); it must hold one number per sample: write the {kind} again"
        )
    out = np.asarray(arr, dtype=np.float64)
    if finite and not np.all(np.isfinite(out)):
        row = int(np.argmax(~np.isfinite(out)))
        raise FileFormatError(
            f"{str(path)!r}: {kind} column {name!r} holds {out[row]} at row {row}; a {kind} "
            f"file holds finite numbers: write the {kind} again"
        )
    return out
