"""Fuzz the readers of simulated runs (issue 26): ``Episode.from_parquet`` on an episode
file mutated column by column, row by row, in its header and byte by byte, and
``load_results`` / ``write_combined`` on a results folder whose run files are cut, flipped
or of another kind. The contract: the reader returns finite data or raises a
ToolUseError with a one-line message; nothing else."""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

import pytest
from fuzz_helpers import assert_finite, count, fuzz_settings, library_call
from fuzz_parquet import _parquet_parts, _write_table, mutated_parquet
from hypothesis import given
from hypothesis import strategies as st


@pytest.fixture(scope="module")
def episode_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A short simulated episode: the drill teacher's run, cut to its first 300 ticks."""
    from tooluse.sim.teacher import seen_action_point, teach_run

    path = tmp_path_factory.mktemp("fuzz-episode") / "run.episode.parquet"
    teach_run("drill", seen_action_point("drill"), seed=0).episode.to_parquet(path)
    table, _ = _parquet_parts(path)
    _write_table(table.slice(0, 300), path)
    return path


def _check_episode(ep: Any) -> None:
    assert_finite("episode.times", ep.times)
    for arm in ("left", "right"):
        assert_finite(f"episode.{arm}", ep.ee_positions[arm])
        assert_finite(f"episode.{arm}.q", ep.joint_positions[arm])


@fuzz_settings(100)
@given(data=st.data())
def test_episode_files(episode_file: Path, data: Any) -> None:
    count("episode file")
    from tooluse.sim.episode import Episode

    table, header = _parquet_parts(episode_file)
    mutated = data.draw(mutated_parquet(table, header))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "run.episode.parquet"
        _write_table(mutated, path)
        ep, err = library_call(lambda: Episode.from_parquet(path))
        if err is None:
            _check_episode(ep)


@fuzz_settings(60)
@given(data=st.data())
def test_episode_file_bytes(episode_file: Path, data: Any) -> None:
    count("episode file bytes")
    from tooluse.sim.episode import Episode

    raw = bytearray(episode_file.read_bytes())
    kind = data.draw(st.sampled_from(["cut", "flip", "empty", "other"]))
    if kind == "cut":
        raw = raw[: data.draw(st.integers(0, len(raw) - 1))]
    elif kind == "flip":
        for _ in range(data.draw(st.integers(1, 8))):
            i = data.draw(st.integers(0, len(raw) - 1))
            raw[i] ^= 1 << data.draw(st.integers(0, 7))
    elif kind == "empty":
        raw = bytearray()
    else:
        raw = bytearray(b'{"schema_version": 1}')
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "run.episode.parquet"
        path.write_bytes(bytes(raw))
        ep, err = library_call(lambda: Episode.from_parquet(path))
        if err is None:
            _check_episode(ep)


@fuzz_settings(40)
@given(data=st.data())
def test_results_folders(files: dict[str, Path], data: Any) -> None:
    """A results folder's runs/*.parquet: cut, flipped, another kind of Parquet, a folder."""
    count("results folder")
    import pyarrow as pa
    import pyarrow.parquet as pq

    from tooluse.experiment.runner import RUNS_DIR, load_results, write_combined

    row = {"key": "drill/c00/dmp", "pair_key": "drill/c00", "method": "dmp", "success": True,
           "tool": "drill"}
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        runs = root / RUNS_DIR
        runs.mkdir()
        good = runs / "a.parquet"
        pq.write_table(pa.Table.from_pylist([row]), good)
        raw = bytearray(good.read_bytes())
        kind = data.draw(st.sampled_from(["cut", "flip", "plan", "dir", "nokey", "empty"]))
        bad = runs / "b.parquet"
        if kind == "cut":
            bad.write_bytes(bytes(raw[: data.draw(st.integers(0, len(raw) - 1))]))
        elif kind == "flip":
            i = data.draw(st.integers(0, len(raw) - 1))
            raw[i] ^= 1 << data.draw(st.integers(0, 7))
            bad.write_bytes(bytes(raw))
        elif kind == "plan":
            bad.write_bytes(files["plan"].read_bytes())
        elif kind == "dir":
            bad.mkdir()
        elif kind == "nokey":
            pq.write_table(pa.Table.from_pylist([{"method": "dmp"}]), bad)
        else:
            bad.write_bytes(b"")
        rows, err = library_call(lambda: load_results(root))
        if err is None:
            assert all("key" in r for r in rows)
            _, err = library_call(lambda: write_combined(root))
