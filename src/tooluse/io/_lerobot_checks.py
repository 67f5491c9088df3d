"""What a LeRobot dataset says about itself, checked before the reader trusts it.

``meta/info.json`` (fps, totals, features, the data path template), ``meta/tooluse.json``,
the rows of ``meta/episodes/*.parquet`` and the columns of a data file are all input: a
dataset comes from anywhere. Each check here raises a one-line
:class:`~tooluse.errors.FileFormatError` naming the file, the key (or column), the value
seen and the fix; a data path may not lead out of the dataset folder. Values of a
:class:`~tooluse.io.lerobot.DatasetMapping` (the user's TOML) are checked by the helpers at
the end, with :class:`~tooluse.errors.ValidationError`s naming the key path.
"""

from __future__ import annotations

import math
import re
import string
from collections.abc import Collection, Mapping, Sequence
from pathlib import Path, PurePosixPath
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tooluse._fields import Fields
from tooluse._paths import os_error_message
from tooluse._validate import MAX_MAGNITUDE, as_float, as_int, is_number, seen
from tooluse.errors import FileFormatError, ValidationError

#: Highest frame rate (Hz) a dataset may declare (LeRobot's are 10..200 Hz).
MAX_FPS = 10_000
#: Most episodes a dataset may declare, and most rows one ``meta/episodes`` file may hold.
MAX_EPISODES = 10_000_000
#: Most frames one episode may have (about 2.8 hours at 100 Hz).
MAX_EPISODE_FRAMES = 1_000_000
#: Most rows a data file may hold (LeRobot packs several episodes in one file).
MAX_DATA_FILE_ROWS = 20_000_000
#: Largest chunk or file index a path template is filled with.
MAX_FILE_INDEX = 10**9
#: Longest path template (characters) and most dimensions of a feature's shape.
MAX_TEMPLATE_CHARS = 1024
MAX_SHAPE_DIMS = 8
#: Format specs allowed in a path template: zero-padded integers, ``{chunk_index:03d}``.
_SPEC = re.compile(r"0?[1-9]?d?")
#: The columns of ``meta/episodes`` the reader uses.
EPISODE_COLUMNS = ("episode_index", "length", "data/chunk_index", "data/file_index")

INFO_FIX = "fix the dataset's meta/info.json or export the dataset again"
TOOLUSE_FIX = "fix meta/tooluse.json or export the dataset again (tooluse export-dataset)"
PARQUET_FIX = "is it truncated or corrupt? download or export the dataset again"


# ---------------------------------------------------------------------- info.json
def check_info(info: Any, source: str, root: str) -> dict[str, Any]:
    """``info`` (the decoded ``meta/info.json`` of the dataset ``root``) if every key the
    reader uses is sound: LeRobot v3.x first (another version gets the hint to convert)."""
    f = Fields(source, INFO_FIX)
    if not isinstance(info, Mapping):
        raise FileFormatError(f"{source} must hold a JSON object {{\"codebase_version\": ...}}, "
                              f"got {type(info).__name__} {seen(info)}; {INFO_FIX}")
    d = info
    version = f.get("", d, "codebase_version")
    if not isinstance(version, str):
        f.fail("codebase_version", f"must be a string like 'v3.0', got {seen(version)}")
    if not version.startswith("v3."):
        raise FileFormatError(
            f"{root!r} is a LeRobot {seen(version) if version else 'unknown-version'} dataset; "
            "tooluse reads v3.x (convert it with LeRobot's convert_dataset_v21_to_v30 first)")
    fps = f.get("", d, "fps")
    if isinstance(fps, float) and fps.is_integer():  # 30.0: a whole number written as float
        fps = int(fps)
    fps = f.integer("fps", fps, low=1, high=MAX_FPS)
    f.integer("total_episodes", f.get("", d, "total_episodes"), low=0, high=MAX_EPISODES)
    if d.get("total_frames") is not None:
        f.integer("total_frames", d["total_frames"], low=0)
    feats = f.mapping("features", f.get("", d, "features"))
    for name, feat in feats.items():
        check_feature(f, name, feat)
    check_template(f, "data_path", f.get("", d, "data_path"), ("chunk_index", "file_index"))
    if d.get("video_path") is not None:
        check_template(f, "video_path", d["video_path"],
                       ("video_key", "chunk_index", "file_index"))
    return {**d, "fps": fps}


def check_feature(f: Fields, name: Any, feat: Any) -> None:
    where = f"features[{seen(name)}]"
    d = f.mapping(where, feat)
    f.string(f"{where}.dtype", f.get(where, d, "dtype"))
    shape = f.sequence(f"{where}.shape", f.get(where, d, "shape"), max_len=MAX_SHAPE_DIMS)
    for k, s in enumerate(shape):
        f.integer(f"{where}.shape[{k}]", s, low=0)
    names = d.get("names")
    if names is None:
        return
    if isinstance(names, Mapping):  # LeRobot v2 style {"motors": [...]}
        for key, value in names.items():
            if value is not None:
                _names_list(f, f"{where}.names[{seen(key)}]", value)
        return
    _names_list(f, f"{where}.names", names)


def _names_list(f: Fields, where: str, value: Any) -> None:
    names = f.sequence(where, value)
    for k, n in enumerate(names):
        if not isinstance(n, str):
            f.fail(f"{where}[{k}]", f"must be a column name (a string), got {seen(n)}")


def check_template(f: Fields, key: str, value: Any, fields: Collection[str]) -> str:
    """A path template with only ``fields`` (integer format specs allowed), relative and
    without ``..``."""
    text = f.string(key, value)
    if len(text) > MAX_TEMPLATE_CHARS:
        f.fail(key, f"is {len(text)} characters long; a path template has at most "
                    f"{MAX_TEMPLATE_CHARS}")
    allowed = " and ".join("{" + n + "}" for n in fields)
    try:
        parts = list(string.Formatter().parse(text))
    except ValueError as exc:
        f.fail(key, f"is not a path template ({exc}), got {seen(text)}")
    for _literal, name, spec, conversion in parts:
        if name is None:
            continue
        shown = "{" + name + "}" if _plain_key(name) or name == "" else seen(name)
        if name not in fields:
            f.fail(key, f"has the field {shown}; a template may hold only {allowed}, got "
                        f"{seen(text)}")
        if conversion is not None or (spec and _SPEC.fullmatch(spec) is None):
            f.fail(key, f"formats {shown} with {seen((conversion and '!' + conversion) or spec)}"
                        "; only integer widths such as {chunk_index:03d} are allowed")
    sample = text.format(**{n: 0 for n in fields})
    relative_path(f, key, sample)
    return text


def relative_path(f: Fields, key: str, text: str) -> PurePosixPath:
    """``text`` as a relative path inside the dataset: no absolute path, no ``..``."""
    if "\0" in text or not text.strip():
        f.fail(key, f"gives the path {seen(text)}; it must name a file in the dataset folder")
    p = PurePosixPath(text)
    if p.is_absolute() or ".." in p.parts:
        f.fail(key, f"gives the path {seen(text)}, outside the dataset folder; paths in a "
                    "dataset are relative to it and never go up ('..')")
    return p


def dataset_file(root: Path, info: Mapping[str, Any], info_source: str,
                 chunk: int, file: int) -> Path:
    """The data file of ``chunk``/``file`` from ``data_path``, checked to lie (after links
    are resolved) inside the dataset folder ``root``."""
    f = Fields(info_source, INFO_FIX)
    text = str(info["data_path"]).format(chunk_index=chunk, file_index=file)
    rel = relative_path(f, "data_path", text)
    path = root / rel
    inside(root, path, f"data_path {seen(str(info['data_path']))}")
    return path


def inside(root: Path, path: Path, what: str) -> None:
    """Refuse ``path`` if it resolves (links followed) outside ``root``."""
    try:
        real, top = path.resolve(), root.resolve()
    except (OSError, RuntimeError) as exc:  # a link loop, a name too long
        why = os_error_message(exc) if isinstance(exc, OSError) else str(exc)
        raise FileFormatError(f"{str(path)!r} ({what}) cannot be opened ({why})") from exc
    if not real.is_relative_to(top):
        raise FileFormatError(
            f"{str(path)!r} ({what}) resolves to {str(real)!r}, outside the dataset folder "
            f"{str(top)!r}; a dataset's files must lie inside it (copy the dataset, e.g. "
            "with huggingface-cli download --local-dir, instead of linking its files)")


# ---------------------------------------------------------------------- meta/tooluse.json
def check_tooluse_meta(own: Any, source: str, episode: int, schema_version: int
                       ) -> tuple[str, dict[str, Any]]:
    """The ``state`` and the entry of ``episode`` in ``meta/tooluse.json``, checked."""
    from tooluse._schema import ARMS, check_schema

    f = Fields(source, TOOLUSE_FIX)
    d = f.mapping("tooluse.json", own)
    check_schema("lerobot-dataset", dict(d), schema_version, source)
    state = f.string("state", f.get("", d, "state"), ("joints", "pose"))
    episodes = f.sequence("episodes", f.get("", d, "episodes"))
    if episode >= len(episodes):
        raise ValidationError(f"episode {seen(episode)} is out of range: {source} lists "
                              f"{len(episodes)} episodes (0..{len(episodes) - 1})")
    where = f"episodes[{episode}]"
    meta = f.mapping(where, episodes[episode])
    out = {
        "tool": f.tool(f"{where}.tool", f.get(where, meta, "tool")),
        "tool_arm": f.string(f"{where}.tool_arm", f.get(where, meta, "tool_arm"), ARMS),
        "source": f.string(f"{where}.source", meta.get("source", "")),
        "metadata": dict(f.mapping(f"{where}.metadata", meta.get("metadata", {}))),
    }
    try:
        check_json_values(f"{where}.metadata", out["metadata"])
    except ValidationError as exc:
        raise FileFormatError(f"{source}: {exc}; {TOOLUSE_FIX}") from exc
    return state, out


def check_json_values(where: str, value: Any, depth: int = 0) -> None:
    """``value`` holds only what a JSON header keeps: strings, finite numbers, booleans,
    null, lists and objects with string keys (nested at most 32 deep)."""
    if depth > 32:
        raise ValidationError(f"{where} is nested more than 32 levels deep")
    if value is None or isinstance(value, str | bool):
        return
    if isinstance(value, int):
        if value.bit_length() > 64:
            raise ValidationError(f"{where} must be a 64-bit integer, got {seen(value)}")
        return
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValidationError(f"{where} must be a finite number, got {value!r}")
        return
    if isinstance(value, Mapping):
        for k, v in value.items():
            if not isinstance(k, str):
                raise ValidationError(f"{where} has the key {seen(k)}; keys must be strings")
            check_json_values(f"{where}.{k}", v, depth + 1)
        return
    if isinstance(value, list | tuple):
        for k, v in enumerate(value):
            check_json_values(f"{where}[{k}]", v, depth + 1)
        return
    raise ValidationError(f"{where} must be a string, number, boolean, list or table, got "
                          f"{type(value).__name__} {seen(value)}")


# ---------------------------------------------------------------------- Parquet files
def parquet_file(path: Path, what: str) -> Any:
    """``pyarrow.parquet.ParquetFile`` of ``path``; any failure is a FileFormatError."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        return pq.ParquetFile(path)
    except (pa.ArrowException, OSError, ValueError, TypeError, IndexError) as exc:
        raise parquet_error(path, what, exc) from exc


def parquet_error(path: Path, what: str, exc: BaseException) -> FileFormatError:
    reason = " ".join(str(exc).split())[:200] or type(exc).__name__
    return FileFormatError(f"{str(path)!r} ({what}) is not a readable Parquet file "
                           f"({reason}); {PARQUET_FIX}")


def read_columns(path: Path, what: str, columns: Sequence[str], *,
                 required: Sequence[str], max_rows: int) -> Any:
    """The ``columns`` of ``path`` that it has (a pyarrow table), after checking that it
    has the ``required`` ones and at most ``max_rows`` rows."""
    import pyarrow as pa

    pf = parquet_file(path, what)
    try:
        names = list(pf.schema_arrow.names)
        rows = int(pf.metadata.num_rows)
    except (pa.ArrowException, OSError, ValueError, TypeError) as exc:
        raise parquet_error(path, what, exc) from exc
    missing = [c for c in required if c not in names]
    if missing:
        shown = ", ".join(seen(n) for n in names[:6]) + (", ..." if len(names) > 6 else "")
        raise FileFormatError(f"{str(path)!r} ({what}) has no column {missing[0]!r} (it has "
                              f"{len(names)}: {shown or 'none'}); {PARQUET_FIX}")
    if rows > max_rows:
        raise FileFormatError(f"{str(path)!r} ({what}) has {rows} rows, more than the limit "
                              f"of {max_rows}; split the dataset into smaller files")
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise FileFormatError(f"{str(path)!r} ({what}) has the column {dup!r} twice; "
                              f"{PARQUET_FIX}")
    wanted = [c for c in dict.fromkeys(columns) if c in names]
    try:
        table = pf.read(columns=wanted)
    except (pa.ArrowException, OSError, ValueError, TypeError, IndexError,
            MemoryError) as exc:
        raise parquet_error(path, what, exc) from exc
    if table.num_rows != rows:
        raise FileFormatError(f"{str(path)!r} ({what}) holds {table.num_rows} rows, its "
                              f"footer says {rows}; {PARQUET_FIX}")
    return table


def int_column(table: Any, name: str, path: Path, what: str) -> NDArray[np.int64]:
    """Column ``name`` of ``table`` as int64: integers, no nulls."""
    import pyarrow as pa

    col = table.column(name)
    if not pa.types.is_integer(col.type):
        raise FileFormatError(f"{str(path)!r} ({what}): column {name!r} must hold integers, "
                              f"got {col.type}; {PARQUET_FIX}")
    if col.null_count:
        k = _first_null(col)
        raise FileFormatError(f"{str(path)!r} ({what}): column {name!r} is null at row {k}; "
                              f"{PARQUET_FIX}")
    values = np.asarray(col.to_numpy())
    if values.dtype == np.uint64 and values.size and int(values.max()) > np.iinfo(np.int64).max:
        raise FileFormatError(f"{str(path)!r} ({what}): column {name!r} holds "
                              f"{int(values.max())}, beyond int64; {PARQUET_FIX}")
    return values.astype(np.int64)


def _first_null(col: Any) -> int:
    import pyarrow as pa

    arr = pa.concat_arrays(col.chunks) if isinstance(col, pa.ChunkedArray) else col
    mask = np.asarray(arr.is_null().to_numpy(zero_copy_only=False))
    return int(np.argmax(mask))


def numeric_rows(col: Any, feature: str, path: Path) -> NDArray[np.float64]:
    """A feature column as an (N, W) float64 array: numbers or booleans per row, or lists
    of them of one length; strings, nested or ragged lists and nulls are refused."""
    import pyarrow as pa
    import pyarrow.compute as pc

    where = f"{str(path)!r}: feature {feature!r}"
    typ = col.type

    def numeric(t: Any) -> bool:
        return bool(pa.types.is_integer(t) or pa.types.is_floating(t)
                    or pa.types.is_boolean(t))

    n = len(col)
    arr = pa.concat_arrays(col.chunks) if col.num_chunks != 1 else col.chunk(0)
    if arr.null_count:
        raise FileFormatError(f"{where} is null at row {_first_null(arr)}; {PARQUET_FIX}")
    if numeric(typ):
        values = np.asarray(arr.to_numpy(zero_copy_only=False), dtype=np.float64)
        return values.reshape(n, 1)
    if not (pa.types.is_list(typ) or pa.types.is_large_list(typ)
            or pa.types.is_fixed_size_list(typ)):
        raise FileFormatError(f"{where} holds {typ}; tooluse reads features of numbers or of "
                              "lists of numbers")
    if not numeric(typ.value_type):
        raise FileFormatError(f"{where} holds lists of {typ.value_type}; tooluse reads "
                              "features of numbers or of lists of numbers")
    lengths = np.asarray(pc.list_value_length(arr).to_numpy(zero_copy_only=False))
    if n and np.any(lengths != lengths[0]):
        k = int(np.argmax(lengths != lengths[0]))
        raise FileFormatError(f"{where} has rows of different lengths ({int(lengths[0])} at "
                              f"row 0, {int(lengths[k])} at row {k}); {PARQUET_FIX}")
    flat = arr.flatten()
    if flat.null_count:
        k = int(np.argmax(np.asarray(flat.is_null().to_numpy(zero_copy_only=False))))
        raise FileFormatError(f"{where} has a null value in row {k // max(int(lengths[0]), 1)}"
                              f"; {PARQUET_FIX}")
    width = int(lengths[0]) if n else 0
    values = np.asarray(flat.to_numpy(zero_copy_only=False), dtype=np.float64)
    return values.reshape(n, width)


def check_finite_rows(values: NDArray[np.float64], where: str, names: Sequence[str]) -> None:
    """Refuse NaN, inf or a magnitude beyond ``MAX_MAGNITUDE`` in the picked columns."""
    bad = ~np.isfinite(values) | (np.abs(np.nan_to_num(values)) > MAX_MAGNITUDE)
    if bad.any():
        k, j = (int(i) for i in np.argwhere(bad)[0])
        raise FileFormatError(
            f"{where}: column {names[j]!r} is {float(values[k, j])!r} at frame {k}; tooluse "
            f"reads finite values with |value| <= {MAX_MAGNITUDE:g} (check the dataset and "
            "the mapping's columns)")


# ---------------------------------------------------------------------- mapping values
def check_keys(where: str, data: Mapping[Any, Any], known: Collection[str]) -> None:
    """Refuse keys of ``data`` not in ``known``, naming the full key path."""
    unknown = [k for k in data if k not in known]
    if unknown:
        shown = ", ".join(f"{where}.{k}" if _plain_key(k) else f"{where}[{seen(k)}]"
                          for k in unknown[:5])
        raise ValidationError(f"{shown}: unknown key{'s' if len(unknown) > 1 else ''} "
                              f"(known in {where}: {', '.join(known)}); check the spelling")


def _plain_key(key: object) -> bool:
    return isinstance(key, str) and 0 < len(key) <= 60 and key.isprintable() and " " not in key


def check_table(where: str, value: Any, fix: str = "") -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ValidationError(f"{where} must be a table, got {seen(value)}"
                              f"{'; ' + fix if fix else ''}")
    return value


def check_choice(where: str, value: Any, choices: Sequence[str]) -> str:
    if not isinstance(value, str) or value not in choices:
        raise ValidationError(f"{where} must be one of {list(choices)}, got {seen(value)}")
    return value


def check_numbers(where: str, value: Any, n: int, fix: str) -> tuple[float, ...]:
    """A list of ``n`` finite numbers (not booleans, not strings), |value| <= MAX_MAGNITUDE."""
    if not isinstance(value, list | tuple) or len(value) != n:
        raise ValidationError(f"{where} must be a list of {n} numbers, got {seen(value)}; "
                              f"{fix}")
    out = []
    for k, v in enumerate(value):
        if not is_number(v):
            raise ValidationError(f"{where}[{k}] must be a number, got {seen(v)}; {fix}")
        out.append(as_float(f"{where}[{k}]", v, low=-MAX_MAGNITUDE, high=MAX_MAGNITUDE,
                            fix=fix))
    return tuple(out)


def check_column_ref(where: str, value: Any) -> str | int:
    """A column: a name (non-empty string) or a position (an integer >= 0)."""
    if isinstance(value, str) and value:
        return value
    if is_number(value) and isinstance(value, int | np.integer):
        return as_int(where, value, low=0, high=MAX_FILE_INDEX)
    raise ValidationError(f"{where} must be a column name (a string) or a position (an "
                          f"integer >= 0), got {seen(value)}")


__all__ = [
    "EPISODE_COLUMNS",
    "MAX_DATA_FILE_ROWS",
    "MAX_EPISODES",
    "MAX_EPISODE_FRAMES",
    "MAX_FPS",
    "check_choice",
    "check_column_ref",
    "check_finite_rows",
    "check_info",
    "check_json_values",
    "check_keys",
    "check_numbers",
    "check_table",
    "check_tooluse_meta",
    "dataset_file",
    "int_column",
    "numeric_rows",
    "parquet_file",
    "read_columns",
]
