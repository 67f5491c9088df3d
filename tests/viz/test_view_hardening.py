"""``tooluse view`` hardening (issue 26): sizes bounded before allocation, inputs that are
not what they claim are FileFormatErrors naming the file, the output is checked against
the inputs and written atomically, no threads are left behind, wrong types are refused."""

from __future__ import annotations

import json
import math
import os
import sys
import threading
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

rr = pytest.importorskip("rerun")

from tooluse.cli import main  # noqa: E402
from tooluse.errors import (  # noqa: E402
    FileFormatError,
    OutputPathError,
    ToolUseError,
    ValidationError,
)
from tooluse.viz import Source, ViewOptions, detect_kind, load_sources, write_recording  # noqa: E402
from tooluse.viz.log import MAX_CAMERA_FRAMES, camera_frames, check_camera_frames  # noqa: E402
from tooluse.viz.recording import serve_recording  # noqa: E402
from tooluse.viz.sources import clean_name, load_object, unique_names  # noqa: E402

FAST = ViewOptions(robot=False, geometry=False, camera_fps=0.0)


def _cli(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    with pytest.raises(SystemExit) as exc:
        main(args)
    return int(exc.value.code or 0), capsys.readouterr().err


def _one_line_error(code: int, err: str) -> None:
    assert code == 2, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), err


# ------------------------------------------------------------------ sizes
@pytest.mark.parametrize("fps", ["inf", "1e9", "nan", "-1", "31", "1e400"])
def test_camera_fps_is_bounded(synthetic_files: dict[str, Path], tmp_path: Path, fps: str,
                               capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "v.rrd"
    code, err = _cli(["view", str(synthetic_files["demo"]), "-o", str(out), "--camera-fps", fps],
                     capsys)
    _one_line_error(code, err)
    assert "--camera-fps" in err and not out.exists()


@pytest.mark.parametrize("kwargs", [
    {"camera_fps": math.inf}, {"camera_fps": 1e9}, {"camera_fps": math.nan},
    {"camera_fps": -0.5}, {"camera_fps": "2"}, {"camera_fps": None},
    {"image_size": (0, 0)}, {"image_size": (100_000, 100_000)}, {"image_size": (320,)},
    {"image_size": "320x240"}, {"image_size": (320.0, 240.0)}, {"image_size": (2000, 240)},
    {"robot": "yes"}, {"geometry": 1}, {"antialias": None},
])
def test_view_options_are_checked(kwargs: dict[str, Any]) -> None:
    with pytest.raises(ValidationError, match="ViewOptions"):
        ViewOptions(**kwargs)


def test_the_number_of_camera_frames_is_bounded_before_rendering(
    sim_files: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    long = SimpleNamespace(times=np.linspace(0.0, 3600.0, 11), duration=3600.0)
    src = Source("episode", long, "long")
    assert camera_frames(long.times, 30.0) == 108_001
    with pytest.raises(ValidationError, match=f"more than the limit of {MAX_CAMERA_FRAMES}"):
        check_camera_frames([src], ViewOptions(camera_fps=30.0))
    check_camera_frames([src], ViewOptions(camera_fps=1.0))  # 3601 frames: fine
    # a real episode, with the limit lowered: refused before anything is rendered
    from tooluse.viz import log

    monkeypatch.setattr(log, "MAX_CAMERA_FRAMES", 5)

    def no_render(*args: Any, **kwargs: Any) -> None:
        raise AssertionError("rendered before the frame count was checked")

    monkeypatch.setattr(log, "_camera", no_render)
    with pytest.raises(ValidationError, match="--camera-fps"):
        write_recording([sim_files["episode"]], tmp_path / "v.rrd",
                        options=ViewOptions(robot=False, geometry=False, camera_fps=30.0))
    assert list(tmp_path.iterdir()) == []


def test_sources_must_hold_what_their_kind_says(synthetic_files: dict[str, Path],
                                                tmp_path: Path) -> None:
    with pytest.raises(ValidationError, match=r"Source\.kind"):
        Source("bag", object(), "x")
    with pytest.raises(ValidationError, match=r"Source\.name"):
        Source("plan", object(), "a/b")
    with pytest.raises(ValidationError, match="must hold a Plan"):
        write_recording([Source("plan", "not a plan", "p")], tmp_path / "v.rrd", options=FAST)
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------ inputs
def _bad_input(tmp_path: Path, what: str) -> Path:
    if what == "undecodable.json":
        p = tmp_path / "m.json"
        p.write_bytes(b'{"kind": "model", "x": "\xff\xfe"}')
    elif what == "deep.json":
        p = tmp_path / "m.json"
        p.write_text("[" * 100_000 + "]" * 100_000)
    elif what == "huge-int.json":
        p = tmp_path / "m.json"
        p.write_text('{"kind": "model", "n": ' + "9" * 10_000 + "}")
    elif what == "empty.json":
        p = tmp_path / "m.json"
        p.write_bytes(b"")
    elif what == "empty.parquet":
        p = tmp_path / "e.parquet"
        p.write_bytes(b"")
    elif what == "text.parquet":
        p = tmp_path / "t.parquet"
        p.write_text("not parquet at all\n")
    elif what == "folder":
        p = tmp_path / "d.parquet"
        p.mkdir()
    elif what == "missing":
        p = tmp_path / "nope.parquet"
    elif what == "fifo":
        p = tmp_path / "f.parquet"
        os.mkfifo(p)
    else:
        raise AssertionError(what)
    return p


BAD = ["undecodable.json", "deep.json", "huge-int.json", "empty.json", "empty.parquet",
       "text.parquet", "folder", "missing", "fifo"]


@pytest.mark.parametrize("what", BAD)
def test_inputs_that_are_not_what_they_claim(tmp_path: Path, what: str,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    if what == "fifo" and not hasattr(os, "mkfifo"):
        pytest.skip("no FIFOs here")
    p = _bad_input(tmp_path, what)
    with pytest.raises(FileFormatError) as exc:
        load_sources([p])
    assert str(p) in str(exc.value) and "\n" not in str(exc.value)
    code, err = _cli(["view", str(p), "-o", str(tmp_path / "v.rrd")], capsys)
    _one_line_error(code, err)
    assert not (tmp_path / "v.rrd").exists()


def _truncated(src: Path, dst: Path, keep: float) -> Path:
    data = src.read_bytes()
    dst.write_bytes(data[: int(len(data) * keep)])
    return dst


@pytest.mark.parametrize("keep", [0.1, 0.5, 0.9, 0.99])
def test_truncated_parquet_files(synthetic_files: dict[str, Path], tmp_path: Path,
                                 keep: float) -> None:
    for key in ("demo", "plan"):
        p = _truncated(synthetic_files[key], tmp_path / f"{key}.parquet", keep)
        with pytest.raises(FileFormatError, match=str(p.name)):
            load_sources([p])


def test_a_parquet_file_of_another_kind(synthetic_files: dict[str, Path],
                                        tmp_path: Path) -> None:
    """A demonstration whose header claims it is a plan (or an episode)."""
    import pyarrow.parquet as pq

    table = pq.read_table(synthetic_files["demo"])
    meta = dict(table.schema.metadata)
    for kind in ("plan", "episode", "model"):
        header = json.loads(meta[b"tooluse"])
        header["kind"] = kind
        p = tmp_path / f"as_{kind}.parquet"
        pq.write_table(table.replace_schema_metadata(
            {**meta, b"tooluse": json.dumps(header).encode()}), p)
        with pytest.raises(ToolUseError) as exc:
            load_sources([p])
        assert isinstance(exc.value, FileFormatError | ValidationError)
        assert "\n" not in str(exc.value)
    deep = tmp_path / "deep.parquet"
    pq.write_table(table.replace_schema_metadata({b"tooluse": b"[" * 50_000}), deep)
    with pytest.raises(FileFormatError, match="tooluse metadata"):
        detect_kind(deep)


def _episode_variant(src: Path, dst: Path, how: str) -> Path:
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pq.read_table(src)
    meta = dict(table.schema.metadata)
    if how == "no-left-target":
        table = table.remove_column(table.column_names.index("left_target_x"))
    elif how == "nan-tip-quaternion":
        col = table.column("tip_qx").to_numpy().copy()
        col[len(col) // 2] = math.nan
        table = table.set_column(table.column_names.index("tip_qx"), "tip_qx", pa.array(col))
    elif how == "nan-time":
        col = table.column("time").to_numpy().copy()
        col[3] = math.nan
        table = table.set_column(table.column_names.index("time"), "time", pa.array(col))
    elif how == "no-neutral":
        header = json.loads(meta[b"tooluse"])
        header["neutral"] = {}
        meta[b"tooluse"] = json.dumps(header).encode()
    pq.write_table(table.replace_schema_metadata(meta), dst)
    return dst


@pytest.mark.parametrize("how", ["no-left-target", "nan-tip-quaternion", "nan-time",
                                 "no-neutral"])
def test_episodes_the_viewer_cannot_show(sim_files: dict[str, Path], tmp_path: Path,
                                         how: str) -> None:
    """Read by Episode.from_parquet, then a KeyError/ValueError deep in the logging."""
    p = _episode_variant(sim_files["episode"], tmp_path / "e.episode.parquet", how)
    with pytest.raises(FileFormatError) as exc:
        write_recording([p], tmp_path / "v.rrd", options=FAST)
    assert str(p) in str(exc.value) and "\n" not in str(exc.value)
    assert not (tmp_path / "v.rrd").exists()


# ------------------------------------------------------------------ the output
def test_an_output_that_is_an_input_is_refused(synthetic_files: dict[str, Path],
                                               tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    rrd = tmp_path / "v.rrd"
    write_recording([synthetic_files["demo"]], rrd, options=FAST)
    data = rrd.read_bytes()
    link = tmp_path / "link.rrd"
    link.symlink_to(rrd)
    for out in (rrd, link):
        code, err = _cli(["view", str(synthetic_files["demo"]), str(rrd), "-o", str(out)],
                         capsys)
        _one_line_error(code, err)
        assert "is the input" in err
        with pytest.raises(OutputPathError, match="is the input"):
            write_recording([synthetic_files["demo"], rrd], out, options=FAST)
    assert rrd.read_bytes() == data


@pytest.mark.parametrize("out", ["", "adir", "afile/v.rrd", "dangling.rrd", "v.txt",
                                 "x" * 300 + ".rrd"])
def test_awkward_outputs_are_refused(synthetic_files: dict[str, Path], tmp_path: Path,
                                     out: str, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "adir").mkdir()
    (tmp_path / "afile").write_text("x")
    (tmp_path / "dangling.rrd").symlink_to(tmp_path / "nowhere" / "v.rrd")
    target = str(tmp_path / out) if out else ""
    code, err = _cli(["view", str(synthetic_files["demo"]), "-o", target], capsys)
    _one_line_error(code, err)
    with pytest.raises(OutputPathError):
        write_recording([synthetic_files["demo"]], target, options=FAST)


def test_a_failed_recording_leaves_the_old_file(synthetic_files: dict[str, Path],
                                                tmp_path: Path,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    rrd = tmp_path / "v.rrd"
    write_recording([synthetic_files["demo"]], rrd, options=FAST)
    data = rrd.read_bytes()
    from tooluse.viz import recording

    def broken(*args: Any, **kwargs: Any) -> Any:
        raise KeyboardInterrupt

    monkeypatch.setattr(recording, "log_sources", broken)
    with pytest.raises(KeyboardInterrupt):
        write_recording([synthetic_files["demo"]], rrd, options=FAST)
    assert rrd.read_bytes() == data
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v.rrd"]


# ------------------------------------------------------------------ threads
def _threads() -> int:
    """OS threads of this process (Rerun's are native: threading does not see them)."""
    if sys.platform.startswith("linux"):
        return len(os.listdir("/proc/self/task"))
    return threading.active_count()  # pragma: no cover


def test_write_recording_leaves_no_threads_behind(synthetic_files: dict[str, Path],
                                                  tmp_path: Path) -> None:
    write_recording([synthetic_files["demo"]], tmp_path / "warm.rrd", options=FAST)
    before, py_before = _threads(), threading.active_count()
    for k in range(4):
        write_recording([synthetic_files["demo"]], tmp_path / f"v{k}.rrd", options=FAST)
    assert _threads() <= before, "write_recording left threads behind"
    assert threading.active_count() <= py_before
    # the files are whole: one recording, its blueprint, readable
    reader = rr.chunk.RrdReader(tmp_path / "v3.rrd")
    assert len(reader.recordings()) == 1 and len(reader.blueprints()) == 1


def test_a_global_recording_of_the_caller_is_kept(synthetic_files: dict[str, Path],
                                                  tmp_path: Path) -> None:
    mine = rr.RecordingStream("mine", recording_id="mine", make_default=True)
    try:
        write_recording([synthetic_files["demo"]], tmp_path / "v.rrd", options=FAST)
        current = rr.get_global_data_recording()
        assert current is not None and current.get_recording_id() == "mine"
    finally:
        rr.set_global_data_recording(None)  # type: ignore[arg-type]
        mine.disconnect()


# ------------------------------------------------------------------ wrong types
@pytest.mark.parametrize("call", [
    lambda d, o: write_recording(str(d), o),
    lambda d, o: write_recording(d, o),
    lambda d, o: write_recording([3], o),
    lambda d, o: write_recording([None], o),
    lambda d, o: write_recording([], o),
    lambda d, o: write_recording([d], 3),
    lambda d, o: write_recording([d], None),
    lambda d, o: write_recording([d], o, options={"camera_fps": 2}),
    lambda d, o: write_recording([d], o, options=ViewOptions, recording_id=None),
    lambda d, o: write_recording([d], o, recording_id=7),
    lambda d, o: write_recording([d], o, recording_id="x" * 1000),
    lambda d, o: serve_recording([d], web_port=-1),
    lambda d, o: serve_recording([d], web_port=70000),
    lambda d, o: serve_recording([d], grpc_port="9876"),
    lambda d, o: serve_recording([d], open_browser="no"),
    lambda d, o: serve_recording(d),
    lambda d, o: load_sources(str(d)),
    lambda d, o: load_sources([d] * 1001),
    lambda d, o: load_object("plot", d),
    lambda d, o: load_object(None, d),
    lambda d, o: load_object("plan", 3),
    lambda d, o: detect_kind(None),
    lambda d, o: detect_kind(3.5),
    lambda d, o: detect_kind("x" * 300 + ".parquet"),
    lambda d, o: clean_name(None),
    lambda d, o: unique_names("demo"),
    lambda d, o: unique_names([("demonstration", 3)]),
])
def test_public_viz_functions_refuse_wrong_types(synthetic_files: dict[str, Path],
                                                 tmp_path: Path, call: Any) -> None:
    out = tmp_path / "v.rrd"
    with pytest.raises(ToolUseError) as exc:
        call(synthetic_files["demo"], out)
    assert isinstance(exc.value, ValidationError | FileFormatError)
    assert "\n" not in str(exc.value)
    assert not out.exists()


def test_repeated_names_stay_unique() -> None:
    wanted = [("plan", "a"), ("plan", "a"), ("plan", "a_2")]
    names = unique_names(wanted)
    assert len(set(names)) == 3 and names[0] == "a" and names[2] == "a_2"
