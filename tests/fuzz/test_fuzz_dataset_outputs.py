"""Fuzz ``tooluse export-dataset`` and ``import-dataset`` with awkward outputs and inputs
(issue 26): the current and parent folders, folders of the user's, an earlier export with
a file of the user's in it, outputs equal to, inside or around an input, links, files.

The contract: exit 0 or 2 (one line); a failed command changes nothing; a successful one
changes nothing but its output, and an export replaces only a new, empty or earlier export
folder -- every file the user planted is there afterwards, byte for byte."""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import pytest
from fuzz_helpers import assert_cli_contract, count, fuzz_settings, run_cli_in, snapshot
from hypothesis import given
from hypothesis import strategies as st

#: where the command runs (relative to the sandbox's root)
CWDS = ["", "sub"]
SOURCES = ["demo.parquet", "../demo.parquet", "results", "results/paper", "sub", "ds",
           "missing.parquet", "afile", ".", "..", "sub/demo2.parquet", "link_demo.parquet"]
OUTPUTS = [".", "..", "", "./", "ds", "../ds", "ds_dirty", "empty", "../empty", "new",
           "new/deeper", "results", "results/paper", "results/x", "demo.parquet",
           "../demo.parquet", "afile", "afile/x", "link_empty", "sub", "../sub", "x" * 300,
           "ds/meta", "ds/meta/info.json", "map.toml", "../map.toml", "dangling", "/"]
#: files an earlier export in ds/ may lose when it is replaced
REPLACEABLE = "ds/"


@pytest.fixture(scope="module")
def sandbox_template(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from tooluse.io.lerobot import export_dataset
    from tooluse.synthetic import synthetic_demo

    root = tmp_path_factory.mktemp("fuzz-ds-template")
    synthetic_demo("drill", rate=40.0).demo.to_parquet(root / "demo.parquet")
    (root / "sub").mkdir()
    (root / "sub" / "notes.txt").write_text("mine\n")
    synthetic_demo("glue-pen", rate=40.0, seed=1).demo.to_parquet(root / "sub" / "demo2.parquet")
    (root / "results" / "paper").mkdir(parents=True)
    synthetic_demo("tacker", rate=40.0).demo.to_parquet(root / "results" / "paper" / "d.parquet")
    export_dataset([root / "demo.parquet"], root / "ds")
    export_dataset([root / "demo.parquet"], root / "ds_dirty")
    (root / "ds_dirty" / "notes.txt").write_text("my notes\n")
    (root / "empty").mkdir()
    (root / "afile").write_text("a file\n")
    (root / "map.toml").write_text('tool = "drill"\ntool_arm = "right"\n')
    return root


def _sandbox(template: Path, into: Path) -> None:
    shutil.copytree(template, into, dirs_exist_ok=True)
    (into / "link_empty").symlink_to(into / "empty")
    (into / "link_demo.parquet").symlink_to(into / "demo.parquet")
    (into / "dangling").symlink_to(into / "nowhere")


@st.composite
def argv(draw: Any) -> tuple[str, list[str]]:
    cwd = draw(st.sampled_from(CWDS))
    if draw(st.integers(0, 3)) == 0:
        args = ["import-dataset", draw(st.sampled_from(["ds", "../ds", "ds_dirty", "empty"])),
                "-o", draw(st.sampled_from([*OUTPUTS, "out.parquet", "../out.parquet"]))]
        if draw(st.booleans()):
            args += ["--mapping", draw(st.sampled_from(["map.toml", "../map.toml", "afile"]))]
        if draw(st.booleans()):
            args += ["--episode", draw(st.sampled_from(["0", "1", "-1", "x", "99999999999"]))]
        return cwd, args
    sources = draw(st.lists(st.sampled_from(SOURCES), min_size=1, max_size=3))
    args = ["export-dataset", *sources, "-o", draw(st.sampled_from(OUTPUTS))]
    if draw(st.booleans()):
        args += ["--fps", draw(st.sampled_from(["10", "25", "0", "-1", "1000000000", "1001",
                                                "x", "1e3"]))]
    if draw(st.integers(0, 3)) == 0:
        args += ["--state", draw(st.sampled_from(["pose", "joints", "x"]))]
    if draw(st.integers(0, 3)) == 0:
        args += ["--dtype", draw(st.sampled_from(["float64", "int8"]))]
    if draw(st.integers(0, 3)) == 0:
        args += ["--video-size", draw(st.sampled_from(["0x0", "100000x100000", "abc", "320x240"]))]
    if draw(st.integers(0, 5)) == 0:
        args += ["--video"]
    return cwd, args


def _output(args: list[str], cwd: Path) -> Path | None:
    if "-o" not in args[:-1]:
        return None
    return Path(os.path.realpath(cwd / args[args.index("-o") + 1]))


@fuzz_settings(150)
@given(case=argv())
def test_dataset_outputs(sandbox_template: Path, case: tuple[str, list[str]]) -> None:
    cwd_rel, args = case
    count("dataset outputs argv")
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) / "work"
        root.mkdir()
        _sandbox(sandbox_template, root)
        before = snapshot(root)
        cwd = root / cwd_rel
        target = _output(args, cwd)
        # what the output was before: an export may replace only a new or empty folder, or
        # the earlier export in ds/
        try:
            was = ("new" if target is None or not target.exists() else
                   "empty" if target.is_dir() and not any(target.iterdir()) else
                   "export" if target == Path(os.path.realpath(root / "ds")) else "other")
        except OSError:  # a name too long to look at: it cannot exist
            was = "new"
        code, _, err = run_cli_in(cwd, args)
        assert_cli_contract(args, code, err)
        after = snapshot(root)
        out = _output(args, cwd)
        for name, data in before.items():
            where = Path(os.path.realpath(root / name)) if data is not None else root / name
            if code == 0 and out is not None:
                if args[0] == "export-dataset" and name.startswith(REPLACEABLE):
                    continue  # the earlier export, replaced as a whole
                if args[0] == "import-dataset" and where == out:
                    continue  # a file replaced by the demonstration
            assert name in after, f"{name} was deleted by tooluse {args} (exit {code})"
            assert after[name] == data, f"{name} was changed by tooluse {args} (exit {code})"
        if code == 0 and out is not None and args[0] == "export-dataset":
            assert was in ("new", "empty", "export"), \
                f"tooluse {args} replaced {out} ({was} before)"
