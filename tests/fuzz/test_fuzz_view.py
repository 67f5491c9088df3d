"""Fuzz the Rerun viewer: ``tooluse view FILE... -o out.rrd`` with junk option values,
files that are not what they claim and awkward outputs, the readers behind it on files
mutated byte by byte, and the public functions (``ViewOptions``, ``write_recording``,
``load_sources``) with junk arguments. The contract: success (a readable ``.rrd`` with one
recording), or exit 2 / a ToolUseError with one line, and every file that existed before
unchanged."""

from __future__ import annotations

import math
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import pytest
from fuzz_helpers import (
    assert_cli_contract,
    assert_unchanged,
    count,
    fuzz_settings,
    junk,
    library_call,
    mostly,
    run_cli_in,
    snapshot,
    weird_floats,
)
from hypothesis import event, given
from hypothesis import strategies as st

rr = pytest.importorskip("rerun")

fps_values = st.sampled_from(["0", "2", "0.5", "30", "31", "inf", "-inf", "nan", "1e9", "-1",
                              "abc", "", "1e400", "1e-300"])
#: files to show: ours, and ones that are not what they claim
shown = st.sampled_from(["demo.parquet", "plan.parquet", "model.json", "bad.json",
                         "deep.json", "bigint.json", "empty.parquet", "cut.parquet",
                         "text.parquet", "adir", "missing.parquet", "demo.csv", "notes.txt",
                         "fake.parquet", "", "x" * 300 + ".json"])
outputs = st.sampled_from(["out.rrd", "out.rrd", "old.rrd", "demo.parquet", "link.rrd",
                           "adir", "afile/out.rrd", "dangling.rrd", "", ".", "x" * 300 + ".rrd",
                           "out.txt", "new/out.rrd", "out[1].rrd"])


@st.composite
def argv(draw: Any) -> list[str]:
    n = draw(st.integers(1, 3))
    inputs = [draw(mostly(st.sampled_from(["demo.parquet", "plan.parquet", "model.json"]),
                          shown, 0.6)) for _ in range(n)]
    args = ["view", *inputs, "-o", draw(outputs)]
    if draw(mostly(st.just(True), st.just(False), 0.8)):  # the meshes take a second
        args += ["--no-robot", "--no-geometry"]
    if draw(st.booleans()):
        args += ["--camera-fps", draw(fps_values)]
    if draw(st.integers(0, 14)) == 14:  # rare (hypothesis favours 0)
        args.append(draw(st.sampled_from(["--serve", "--web-port", "-o", "--nope"])))
    return args


def _sandbox(root: Path, files: dict[str, Path], old_rrd: Path) -> None:
    for key, name in (("demo", "demo.parquet"), ("plan", "plan.parquet"),
                      ("model", "model.json"), ("csv", "demo.csv")):
        shutil.copyfile(files[key], root / name)
    shutil.copyfile(old_rrd, root / "old.rrd")
    (root / "bad.json").write_bytes(b'{"kind": "model", "x": "\xff\xfe"}')
    (root / "deep.json").write_text("[" * 50_000 + "]" * 50_000)
    (root / "bigint.json").write_text('{"kind": "model", "n": ' + "7" * 5000 + "}")
    (root / "empty.parquet").write_bytes(b"")
    data = files["demo"].read_bytes()
    (root / "cut.parquet").write_bytes(data[: len(data) // 2])
    (root / "text.parquet").write_text("not parquet\n")
    shutil.copyfile(files["model"], root / "fake.parquet")  # JSON named .parquet
    (root / "notes.txt").write_text("notes\n")
    (root / "afile").write_text("not a folder\n")
    (root / "adir").mkdir()
    (root / "dangling.rrd").symlink_to(root / "nowhere" / "x.rrd")
    (root / "link.rrd").symlink_to(root / "demo.parquet")


@pytest.fixture(scope="module")
def old_rrd(files: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> Path:
    from tooluse.viz import ViewOptions, write_recording

    path = tmp_path_factory.mktemp("fuzz-view") / "old.rrd"
    write_recording([files["plan"]], path, options=ViewOptions(robot=False, geometry=False))
    return path


def _check_rrd(path: Path) -> None:
    reader = rr.chunk.RrdReader(path)
    assert len(reader.recordings()) == 1
    assert list(reader.stream())


@fuzz_settings(40)
@given(args=argv())
def test_cli_view(files: dict[str, Path], old_rrd: Path, args: list[str]) -> None:
    count("cli view")
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        _sandbox(root, files, old_rrd)
        before = snapshot(root)
        code, _, err = run_cli_in(root, args)
        assert_cli_contract(args, code, err)
        event(f"exit {code}" + (f": {err[7:47]}" if code else ""))
        after = snapshot(root)
        if code != 0:
            assert_unchanged(before, after)
            return
        out = root / args[args.index("-o") + 1]
        inputs = {(root / a).resolve() for a in args[1:args.index("-o")]}
        assert out.resolve() not in inputs
        assert_unchanged({k: v for k, v in before.items()
                          if (root / k).resolve() != out.resolve()}, after)
        _check_rrd(out)


@fuzz_settings(100)
@given(data=st.data(), key=st.sampled_from(["demo", "plan", "model"]))
def test_view_readers_on_mutated_files(files: dict[str, Path], data: Any, key: str) -> None:
    """Bytes cut, flipped or replaced: a FileFormatError (or another ToolUseError) naming
    nothing but one line, or the file loads."""
    count("view reader, mutated bytes")
    from tooluse.viz import load_sources

    raw = bytearray(files[key].read_bytes())
    op = data.draw(st.sampled_from(["cut", "flip", "splice", "empty", "garbage"]))
    if op == "cut":
        raw = raw[: data.draw(st.integers(0, len(raw) - 1))]
    elif op == "flip":
        for _ in range(data.draw(st.integers(1, 8))):
            i = data.draw(st.integers(0, len(raw) - 1))
            raw[i] ^= 1 << data.draw(st.integers(0, 7))
    elif op == "splice":
        i = data.draw(st.integers(0, len(raw) - 1))
        raw[i:i] = data.draw(st.binary(min_size=1, max_size=64))
    elif op == "empty":
        raw = bytearray()
    else:
        raw = bytearray(data.draw(st.binary(max_size=256)))
    suffix = ".json" if key == "model" else ".parquet"
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"{key}{suffix}"
        path.write_bytes(bytes(raw))
        sources, err = library_call(lambda: load_sources([path]))
        if err is None:
            assert len(sources) == 1 and sources[0].kind in ("demonstration", "plan", "model")


@fuzz_settings(200)
@given(robot=mostly(st.booleans(), junk), geometry=mostly(st.booleans(), junk),
       antialias=mostly(st.booleans(), junk),
       fps=mostly(st.floats(0.0, 30.0), st.one_of(weird_floats, junk)),
       size=mostly(st.tuples(st.integers(16, 1280), st.integers(16, 960)),
                   st.one_of(junk, st.tuples(st.integers(-10, 10**6), st.integers(-10, 10**6)))))
def test_view_options(robot: Any, geometry: Any, antialias: Any, fps: Any, size: Any) -> None:
    count("ViewOptions")
    from tooluse.viz import ViewOptions

    opts, err = library_call(lambda: ViewOptions(robot=robot, geometry=geometry,
                                                 antialias=antialias, camera_fps=fps,
                                                 image_size=size))
    if err is None:
        assert 0.0 <= opts.camera_fps <= 30.0 and math.isfinite(opts.camera_fps)
        assert 16 <= opts.image_size[0] <= 1280 and 16 <= opts.image_size[1] <= 960
        assert all(isinstance(x, bool) for x in (opts.robot, opts.geometry, opts.antialias))


@fuzz_settings(40)
@given(data=st.data())
def test_write_recording_arguments(files: dict[str, Path], data: Any) -> None:
    """Junk inputs, outputs, options and recording ids: a ToolUseError, nothing written,
    or a readable recording."""
    count("write_recording arguments")
    from tooluse.viz import ViewOptions, write_recording

    draw = data.draw
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        shutil.copyfile(files["plan"], root / "plan.parquet")
        inputs = draw(mostly(st.just([str(root / "plan.parquet")]),
                             st.one_of(junk, st.just(str(root / "plan.parquet")),
                                       st.just([root / "plan.parquet"] * 2)), 0.7))
        output = draw(mostly(st.just(str(root / "v.rrd")),
                             st.one_of(junk, st.sampled_from([
                                 str(root / "plan.parquet"), str(root), str(root / "v.txt"),
                                 str(root / ("x" * 300 + ".rrd")), ""])), 0.7))
        options = draw(mostly(st.just(ViewOptions(robot=False, geometry=False)), junk, 0.8))
        rid = draw(mostly(st.just(None), st.one_of(junk, st.just("x" * 300)), 0.8))
        before = snapshot(root)
        cwd = os.getcwd()
        os.chdir(root)  # a relative junk output stays in the sandbox
        try:
            report, err = library_call(lambda: write_recording(inputs, output, options=options,
                                                               recording_id=rid))
        finally:
            os.chdir(cwd)
        if err is None:
            _check_rrd(root / output if not os.path.isabs(output) else Path(output))
            assert report.entities
        else:
            assert_unchanged(before, snapshot(root))
            assert sorted(snapshot(root)) == sorted(before), "a refused recording left files"
