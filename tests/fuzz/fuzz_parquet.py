"""Parquet files mutated column by column, row by row and in their tooluse header: the
strategies the file fuzzers share (plans, demonstrations, episodes, results)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from fuzz_json import _apply, _dumps, _paths, field_values
from hypothesis import strategies as st

from tooluse._parquet import METADATA_KEY


def _parquet_parts(path: Path) -> tuple[Any, dict[str, Any]]:
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    header = json.loads(table.schema.metadata[METADATA_KEY.encode()
                                              if isinstance(METADATA_KEY, str) else METADATA_KEY])
    return table, header


def _column_variant(draw: Any, column: Any) -> Any:
    """``column`` with another type or bad values."""
    import pyarrow as pa

    n = len(column)
    kind = draw(st.sampled_from(["nan", "inf", "string", "list", "struct", "timestamp", "int",
                                 "bool", "null", "short", "huge", "scale"]))
    values = np.asarray(column.to_numpy(zero_copy_only=False))
    if kind in ("nan", "inf"):
        out = values.astype(np.float64)
        out[draw(st.integers(0, n - 1))] = math.nan if kind == "nan" else math.inf
        return pa.array(out)
    if kind == "string":
        return pa.array([str(v) for v in values])
    if kind == "list":
        return pa.array([[float(v)] for v in values.astype(np.float64)])
    if kind == "struct":
        return pa.array([{"v": float(v)} for v in values.astype(np.float64)])
    if kind == "timestamp":
        return pa.array((values.astype(np.float64) * 1e9).astype("int64"),
                        type=pa.timestamp("ns"))
    if kind == "int":
        return pa.array(values.astype(np.float64).astype(np.int64))
    if kind == "bool":
        return pa.array(values.astype(np.float64) > 0.5)
    if kind == "null":
        return pa.nulls(n, type=pa.float64())
    if kind == "short":
        return None  # the caller drops rows instead
    if kind == "huge":
        return pa.array(np.full(n, 1e300))
    return pa.array(values.astype(np.float64) * 10.0 ** draw(st.integers(-12, 12)))


@st.composite
def mutated_parquet(draw: Any, table: Any, header: dict[str, Any]) -> Any:

    kind = draw(st.sampled_from(["column", "column", "drop", "header", "header", "rows"]))
    meta = dict(table.schema.metadata)
    key = METADATA_KEY.encode() if isinstance(METADATA_KEY, str) else METADATA_KEY
    if kind == "column":
        name = draw(st.sampled_from(table.column_names))
        new = _column_variant(draw, table.column(name))
        if new is None:
            table = table.slice(0, draw(st.integers(0, 3)))
        else:
            table = table.set_column(table.column_names.index(name), name, new)
    elif kind == "drop":
        table = table.drop_columns([draw(st.sampled_from(table.column_names))])
    elif kind == "rows":
        n = table.num_rows
        start = draw(st.integers(0, n - 1))
        table = table.slice(start, draw(st.integers(0, n - start)))
    else:
        paths = _paths(header)
        for _ in range(draw(st.integers(1, 2))):
            header = _apply(header, draw(st.sampled_from(paths)),
                            draw(st.sampled_from(["set", "delete", "extra"])),
                            draw(field_values))
        meta[key] = _dumps(header).encode()
        return table.replace_schema_metadata(meta)
    return table.replace_schema_metadata(meta)


def _write_table(table: Any, path: Path) -> None:
    import pyarrow.parquet as pq

    pq.write_table(table, path)
