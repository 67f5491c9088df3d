"""Fuzz ``tooluse sim run``, ``sim render``, ``sim perceive`` and ``sim info`` (issue 26):
junk option values and awkward outputs. The contract: exit 0, or exit 2 with one line, or
(``sim run`` only) exit 1 with the stage outcome printed when a simulated stage fails --
never a traceback; files that existed before are unchanged unless they are the output of
a successful command. Most cases are refused before any simulation, which keeps this cheap.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path
from typing import Any

from fuzz_helpers import (
    assert_cli_contract,
    assert_unchanged,
    count,
    fuzz_settings,
    mostly,
    run_cli_in,
    snapshot,
)
from hypothesis import given
from hypothesis import strategies as st

junk = st.sampled_from(["nan", "inf", "-inf", "1e400", "abc", "", "-1", "0", "1e9", "1e-9",
                        "99999999999999999999", "0x10"])
coords = st.sampled_from(["0.72", "0.0", "-0.05", "0.65", "-0.1"])
images = st.sampled_from(["f.png", "f.jpg", "model.json", "adir", "afile/f.png", "", ".",
                          "dangling.png", "x" * 300 + ".png", "nodir/f.png"])
sizes = st.sampled_from(["64", "640", "0", "-5", "100000", "abc", "1e3", "480"])


@st.composite
def argv(draw: Any) -> list[str]:
    cmd = draw(st.sampled_from(["run", "run", "render", "render", "perceive", "info"]))
    if cmd == "info":
        return ["sim", "info"]
    if cmd == "run":
        args = ["sim", "run", draw(mostly(st.just("model.json"),
                                          st.sampled_from(["afile", "adir", "missing.json",
                                                           "plan.parquet", ""]), 0.5))]
        if draw(mostly(st.just(True), st.just(False), 0.9)):
            args += ["--action-point", *draw(st.lists(mostly(coords, junk, 0.7),
                                                      min_size=3, max_size=3))]
        # every case that could pass validation carries at least one junk value, so few run
        args += ["--yaw", draw(mostly(st.sampled_from(["0", "10"]), junk, 0.4))]
        if draw(st.booleans()):
            args += ["--video", draw(st.sampled_from(["v.mp4", "v.avi", "model.json", "adir",
                                                      "afile/v.mp4", "", "dangling.gif"]))]
        if draw(st.booleans()):
            args += ["--episode", draw(st.sampled_from(["e.parquet", "model.json", "adir",
                                                        "afile/e.parquet", "", "v.mp4"]))]
        if draw(st.booleans()):
            args += ["--duration-scale", draw(mostly(st.just("1.0"), junk, 0.3))]
        if draw(st.booleans()):
            args += ["--execution", draw(st.sampled_from(["aware", "paper", "x", ""]))]
        if draw(st.booleans()):
            args += ["--method", draw(st.sampled_from(["dmp", "x", "sequential-joint"]))]
        if draw(st.booleans()):
            args += ["--seed", draw(st.sampled_from(["0", "-1", "x", "99999999999999999999"]))]
        return args
    if cmd == "render":
        args = ["sim", "render", "-o", draw(images)]
        if draw(st.booleans()):
            args += ["--tool", draw(st.sampled_from(["drill", "glue-pen", "x", ""]))]
        if draw(st.booleans()):
            args += ["--camera", draw(st.sampled_from(["head_camera", "side_camera", "x"]))]
        args += ["--width", draw(mostly(st.just("64"), sizes, 0.3)),
                 "--height", draw(mostly(st.just("48"), sizes, 0.3))]
        if draw(st.booleans()):
            args += ["--action-point", *draw(st.lists(mostly(coords, junk, 0.7),
                                                      min_size=3, max_size=3))]
        if draw(st.booleans()):
            args += ["--tool-arm", draw(st.sampled_from(["left", "right", "x"]))]
        return args
    args = ["sim", "perceive", "--output", draw(images), "--width",
            draw(mostly(st.just("320"), sizes, 0.3)), "--height",
            draw(mostly(st.just("240"), sizes, 0.3))]
    if draw(st.booleans()):
        args += ["--marker-size", draw(mostly(st.just("0.07"), junk, 0.3))]
    if draw(st.booleans()):
        args += ["--marker-id", draw(st.sampled_from(["0", "7", "-1", "50", "x"]))]
    if draw(st.booleans()):
        args += ["--noise", draw(mostly(st.just("2"), junk, 0.3))]
    if draw(st.booleans()):
        args += ["--tool", draw(st.sampled_from(["none", "drill", "x"]))]
    if draw(st.booleans()):
        args += ["--action-point", *draw(st.lists(mostly(coords, junk, 0.7),
                                                  min_size=3, max_size=3))]
    return args


def _sandbox(root: Path, files: dict[str, Path]) -> None:
    shutil.copyfile(files["model"], root / "model.json")
    shutil.copyfile(files["plan"], root / "plan.parquet")
    (root / "afile").write_text("not a folder\n")
    (root / "adir").mkdir()
    (root / "dangling.png").symlink_to(root / "nowhere" / "x.png")
    (root / "dangling.gif").symlink_to(root / "nowhere" / "x.gif")


def _outputs(args: list[str]) -> set[str]:
    out = set()
    for flag in ("-o", "--output", "--video", "--episode"):
        if flag in args[:-1]:
            out.add(args[args.index(flag) + 1])
    return out


@fuzz_settings(60)
@given(args=argv())
def test_sim_cli(files: dict[str, Path], args: list[str]) -> None:
    count("sim cli argv")
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        _sandbox(root, files)
        before = snapshot(root)
        code, out, err = run_cli_in(root, args)
        if code == 1 and args[1] == "run" and "Traceback" not in err:
            assert "failed" in out, f"tooluse {args}: exit 1 without a stage outcome:\n{err}"
            code = 0  # a simulated stage failed: a result, not a bug
        assert_cli_contract(args, code, err)
        after = snapshot(root)
        if code == 0:
            written = {str((root / o).resolve()) for o in _outputs(args)}
            kept = {k: v for k, v in before.items() if str((root / k).resolve()) not in written}
            assert_unchanged(kept, after)
        else:
            assert_unchanged(before, after)
