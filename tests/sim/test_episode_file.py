"""Episode files and results folders read back or fail in one line (issue 26: found by
tests/fuzz/test_fuzz_episode_results.py; before, a NaN, a string column or a bad header
reached the caller or raised TypeError/ValueError/KeyError)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from tooluse._parquet import METADATA_KEY
from tooluse.errors import FileFormatError
from tooluse.sim.episode import Episode


@pytest.fixture(scope="module")
def episode_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from tooluse.sim.teacher import seen_action_point, teach_run

    path = tmp_path_factory.mktemp("episode") / "run.episode.parquet"
    teach_run("glue-pen", seen_action_point("glue-pen"), seed=0).episode.to_parquet(path)
    return path


def _rewrite(src: Path, dst: Path, column: str | None = None, values: object = None,
             header: dict[str, object] | None = None) -> Path:
    table = pq.read_table(src)
    meta = dict(table.schema.metadata)
    if column is not None:
        table = table.set_column(table.column_names.index(column), column, pa.array(values))
    if header is not None:
        key = METADATA_KEY.encode() if isinstance(METADATA_KEY, str) else METADATA_KEY
        doc = json.loads(meta[key])
        doc.update(header)
        meta[key] = json.dumps(doc).encode()
    pq.write_table(table.replace_schema_metadata(meta), dst)
    return dst


def test_round_trip(episode_file: Path) -> None:
    ep = Episode.from_parquet(episode_file)
    assert ep.equals(Episode.from_parquet(episode_file))


@pytest.mark.parametrize(("column", "make", "needle"), [
    ("left_x", lambda n: np.full(n, np.nan), "nan"),
    ("tip_qw", lambda n: np.full(n, 3.0), "unit quaternion"),
    ("time", lambda n: np.zeros(n), "increase"),
    ("button_travel", lambda n: [str(k) for k in range(n)], "str"),
    ("step_index", lambda n: np.full(n, 0.5), "whole numbers"),
    ("step_index", lambda n: np.full(n, 1e300), "whole numbers"),  # warned in the cast
    ("left_qx", lambda n: np.full(n, 1e300), "unit quaternion"),  # overflowed the norm
])
@pytest.mark.filterwarnings("error::RuntimeWarning")
def test_bad_columns(episode_file: Path, tmp_path: Path, column: str, make: object,
                     needle: str) -> None:
    n = pq.read_metadata(episode_file).num_rows
    bad = _rewrite(episode_file, tmp_path / "bad.parquet", column, make(n))  # type: ignore[operator]
    with pytest.raises(FileFormatError, match=needle):
        Episode.from_parquet(bad)


@pytest.mark.parametrize("header", [
    {"collisions": [{"time": "x"}]}, {"collisions": 5}, {"timed_out": "no"},
    {"neutral": {"left": {}}}, {"tool": 7}, {"action_point": None},
])
def test_bad_headers(episode_file: Path, tmp_path: Path, header: dict[str, object]) -> None:
    bad = _rewrite(episode_file, tmp_path / "bad.parquet", header=header)
    with pytest.raises(FileFormatError):
        Episode.from_parquet(bad)


def test_results_folder_with_a_foreign_file(tmp_path: Path) -> None:
    from tooluse.experiment.runner import RUNS_DIR, load_results

    runs = tmp_path / RUNS_DIR
    runs.mkdir()
    pq.write_table(pa.Table.from_pylist([{"method": "dmp"}]), runs / "a.parquet")
    with pytest.raises(FileFormatError, match="run key"):
        load_results(tmp_path)
    (runs / "a.parquet").write_bytes(b"PAR1\x00\x01garbage\nmore\nPAR1")
    with pytest.raises(FileFormatError) as exc:
        load_results(tmp_path)
    assert "\n" not in str(exc.value)
