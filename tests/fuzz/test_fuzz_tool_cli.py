"""Fuzz the commands and options of issue 25: ``sim tool list | show | new``, ``sim teach
--keep-failed`` and ``learn --allow-failed``, with junk values and awkward outputs.

The contract: exit 0, or exit 2 with one line, or (``sim teach`` only) exit 1 with the
teacher's verdict printed -- never a traceback; files that existed before are unchanged
unless they are the output of a successful command (``sim tool new`` never replaces one).
``sim teach`` cases all carry a junk value, so none runs the simulation.
"""

from __future__ import annotations

import dataclasses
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
    mostly,
    run_cli_in,
    snapshot,
)
from hypothesis import given
from hypothesis import strategies as st

names = st.sampled_from(["drill", "glue-pen", "tacker", "my-tool", "Drill", "", "x" * 80,
                         "a--b", "-x", "stapler", "my tool", "ü", "../x", "0"])
outputs = st.sampled_from(["new.toml", "new.json", "spec.toml", "adir", "afile/x.toml", "",
                           ".", "dangling.toml", "x" * 300 + ".toml", "nodir/x.toml",
                           "demo.parquet"])
junk = st.sampled_from(["nan", "inf", "-1", "abc", "", "1e400", "99999999999999999999", "0x10"])


@st.composite
def argv(draw: Any) -> list[str]:
    cmd = draw(st.sampled_from(["list", "show", "show", "new", "new", "new", "teach", "teach",
                                "learn", "learn"]))
    if cmd == "list":
        return ["sim", "tool", "list", *draw(st.sampled_from([[], ["x"], ["--all"]]))]
    if cmd == "show":
        args = ["sim", "tool", "show", draw(names)]
        if draw(st.booleans()):
            args += ["-o", draw(outputs)]
        return args
    if cmd == "new":
        args = ["sim", "tool", "new", draw(names)]
        if draw(mostly(st.just(True), st.just(False), 0.9)):
            args += ["-o", draw(outputs)]
        if draw(st.booleans()):
            args += ["--like", draw(names)]
        return args
    if cmd == "teach":
        args = ["sim", "teach", "-o", draw(outputs), "--keep-failed"]
        if draw(st.booleans()):
            args += ["--tool-spec", draw(st.sampled_from(["spec.toml", "missing.toml", "afile",
                                                          "adir", "demo.parquet"]))]
        else:
            args += ["--tool", draw(names)]
        # at least one junk value: refused before any simulation
        flag = draw(st.sampled_from(["--seed", "--speed", "--yaw", "--demos", "--execution",
                                     "--teacher", "--level"]))
        args += [flag, draw(junk)]
        if draw(st.booleans()):
            args += ["--teacher", draw(st.sampled_from(["human", "scripted", "x"]))]
        return args
    args = ["learn", draw(st.sampled_from(["demo.parquet", "failed.parquet", "failed.parquet",
                                           "missing.parquet", "spec.toml", "afile"])),
            "-o", draw(st.sampled_from(["m.json", "demo.parquet", "adir", "afile/m.json", "",
                                        "dangling.toml"]))]
    if draw(st.booleans()):
        args.append("--allow-failed")
    if draw(st.booleans()):
        args.append("--strict")
    if draw(st.booleans()):
        args += ["--allow-failed", draw(st.sampled_from(["yes", "1"]))]
    return args


@pytest.fixture(scope="module")
def inputs(files: dict[str, Path], demo: Any, tmp_path_factory: pytest.TempPathFactory
           ) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("fuzz-tool-cli")
    failed = root / "failed.parquet"
    meta = {**demo.metadata, "monitor": {"success": False, "failure_reason": "button_missed"}}
    dataclasses.replace(demo, metadata=meta).to_parquet(failed)
    spec = root / "spec.toml"
    from tooluse.sim.tools import builtin_spec_text

    spec.write_text(builtin_spec_text("glue-pen").replace('name = "glue-pen"',
                                                          'name = "my-pen"', 1))
    return {"demo": files["demo"], "failed": failed, "spec": spec}


def _sandbox(root: Path, inputs: dict[str, Path]) -> None:
    shutil.copyfile(inputs["demo"], root / "demo.parquet")
    shutil.copyfile(inputs["failed"], root / "failed.parquet")
    shutil.copyfile(inputs["spec"], root / "spec.toml")
    (root / "afile").write_text("not a folder\n")
    (root / "adir").mkdir()
    (root / "dangling.toml").symlink_to(root / "nowhere" / "x.toml")


def _outputs(args: list[str]) -> set[str]:
    return {args[i + 1] for i, a in enumerate(args[:-1]) if a in ("-o", "--output")}


@fuzz_settings(80)
@given(args=argv())
def test_tool_cli(inputs: dict[str, Path], args: list[str]) -> None:
    count("sim tool / teach --keep-failed / learn --allow-failed argv")
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        _sandbox(root, inputs)
        before = snapshot(root)
        code, out, err = run_cli_in(root, args)
        if code == 1 and args[:2] == ["sim", "teach"] and "Traceback" not in err:
            assert "teacher run: failed" in out, f"tooluse {args}: exit 1 without a verdict"
            code = 0
        assert_cli_contract(args, code, err)
        after = snapshot(root)
        if code == 0 and args[:3] != ["sim", "tool", "new"]:
            written = {str((root / o).resolve()) for o in _outputs(args)}
            kept = {k: v for k, v in before.items() if str((root / k).resolve()) not in written}
            assert_unchanged(kept, after)
        else:  # refused, or sim tool new (which writes only a file that did not exist)
            assert_unchanged(before, after)
        if code == 0 and args[:2] == ["learn"] and args[1] == "failed.parquet":
            assert "--allow-failed" in args, f"tooluse {args}: learned a failed demonstration"
