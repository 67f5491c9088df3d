"""Fuzz the command line in-process (``tooluse.cli.main(argv)``): argument lists of every
reading/writing command with junk option values and awkward output paths. The contract:
exit 0 (the output, when it is ours, reads back with no NaN), or exit 2 with one line on
stderr; never exit 1 (a bug); files that existed before are unchanged, except the output
of a successful command."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path
from typing import Any

import pytest
from fuzz_helpers import (
    assert_cli_contract,
    assert_finite,
    assert_unchanged,
    count,
    fuzz_settings,
    mostly,
    run_cli,
    run_cli_in,
    snapshot,
)
from hypothesis import given
from hypothesis import strategies as st

numbers = st.sampled_from(["0.01", "1e-9", "1e9", "nan", "inf", "-inf", "-1", "0", "abc", "",
                           "1e400", "10000000", "auto", "1,2", "0x10", "2", "0.5", "100"])
#: output names: fresh, existing, an input, under a file, a folder, too long, empty, dangling
#: symlink, a symlink to an input, unknown suffixes
outputs = st.sampled_from([
    "out.json", "out.parquet", "out.csv", "out.png", "out.bag", "out.xyz", "adir/out.json",
    "nodir/out.json", "afile/out.json", "adir", "", "x" * 300 + ".json", "dangling.json",
    "link.parquet", "demo.parquet", "model.json", "plan.parquet", "demo.csv", "afile", ".",
    "ros2out",
])
inputs = st.sampled_from(["demo.parquet", "demo.csv", "model.json", "plan.parquet", "afile",
                          "adir", "missing.parquet", "", "dangling.json", "link.parquet",
                          "x" * 300])


def _opt(name: str, values: st.SearchStrategy[str], p: float = 0.3) -> st.SearchStrategy[list[str]]:
    return st.one_of(st.just([]), values.map(lambda v: [name, v])) if p else st.just([])


@st.composite
def argv(draw: Any) -> list[str]:
    cmd = draw(st.sampled_from(["learn"] * 3 + ["plan"] * 4 + ["inspect"] * 2
                               + ["plot-demo", "export", "export", "import"]))
    args: list[str] = [cmd]
    if cmd == "learn":
        args.append(draw(mostly(st.sampled_from(["demo.parquet", "demo.csv"]), inputs, 0.7)))
        args += ["-o", draw(outputs)]
        args += draw(_opt("--n-basis", mostly(st.sampled_from(["20", "auto"]), numbers, 0.6)))
        args += draw(_opt("--method", st.sampled_from(["dmp", "sequential-joint", "x", ""])))
        args += draw(_opt("--min-duration", numbers))
        args += draw(_opt("--overlap", st.sampled_from(["error", "split", "x"])))
        if args[1].endswith(".csv") or draw(st.booleans()):
            args += ["--tool", draw(st.sampled_from(["drill", "glue-pen", "x", ""])),
                     "--tool-arm", draw(st.sampled_from(["right", "left", "x"]))]
        if "--n-basis" not in args:
            args += ["--n-basis", "20"]  # keep the accepted learns cheap
    elif cmd == "plan":
        args.append(draw(mostly(st.just("model.json"), inputs, 0.7)))
        args += ["--action-point", *draw(st.lists(
            mostly(st.sampled_from(["0.72", "0", "-0.05", "0.6"]), numbers, 0.8),
            min_size=3, max_size=3))]
        args += ["-o", draw(outputs)]
        args += draw(_opt("--dt", mostly(st.sampled_from(["0.01", "0.05"]), numbers, 0.5)))
        args += draw(_opt("--duration-scale", numbers))
        args += draw(_opt("--yaw", numbers))
        args += draw(_opt("--method", st.sampled_from(["dmp", "sequential-cartesian", "x"])))
    elif cmd == "inspect":
        args.append(draw(inputs))
        if draw(st.booleans()):
            args += ["--tool", "drill", "--tool-arm", "right"]
    elif cmd == "plot-demo":
        args.append(draw(mostly(st.just("demo.parquet"), inputs, 0.6)))
        args += ["-o", draw(st.sampled_from(["fig.png", "fig.pdf", "fig.svg", "fig.xyz",
                                             "demo.parquet", "adir", "afile/f.png", ""]))]
    elif cmd == "export":
        args.append(draw(mostly(st.just("plan.parquet"), inputs, 0.7)))
        args += ["-o", draw(outputs), "--no-progress"]
        args += ["--poses-only"] if draw(mostly(st.just(True), st.just(False), 0.8)) else []
        args += draw(_opt("--rate", mostly(st.sampled_from(["50", "100"]), numbers, 0.4)))
        args += draw(_opt("--start-time", numbers))
        if draw(st.booleans()):
            args += ["--ros2", "--storage", draw(st.sampled_from(["sqlite3", "mcap", "x"]))]
    else:
        args.append(draw(mostly(st.just("demo.bag"), inputs, 0.7)))
        args += ["-o", draw(outputs), "--no-progress", "--tool",
                 draw(st.sampled_from(["glue-pen", "x"])), "--tool-arm", "right"]
        args += draw(_opt("--min-press", numbers))
        args += draw(_opt("--marker-id", st.sampled_from(["7", "3", "-1", "x", "99999999999"])))
        args += draw(_opt("--time", st.sampled_from(["header", "receive", "x"])))
    if draw(st.integers(0, 19)) == 0:  # an unknown option or a missing value
        args.append(draw(st.sampled_from(["--nope", "-o", "--dt", "--help"])))
    return args


@pytest.fixture(scope="session")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "io"))
    from bagfactory import write_synthetic_bag

    path = tmp_path_factory.mktemp("fuzz-cli-bag") / "demo.bag"
    write_synthetic_bag(path, "ros1")
    return path


def _sandbox(root: Path, files: dict[str, Path], bag: Path, with_bag: bool) -> None:
    for key, name in (("demo", "demo.parquet"), ("csv", "demo.csv"), ("model", "model.json"),
                      ("plan", "plan.parquet")):
        shutil.copyfile(files[key], root / name)
    if with_bag:
        shutil.copyfile(bag, root / "demo.bag")
    (root / "afile").write_text("not a directory\n")
    (root / "adir").mkdir()
    (root / "dangling.json").symlink_to(root / "nowhere" / "x.json")
    (root / "link.parquet").symlink_to(root / "demo.parquet")


def _check_output(command: str, path: Path) -> None:
    """What a successful command wrote reads back as its kind, with no NaN."""
    if command == "learn":
        from tooluse.model import ToolUseModel

        model = ToolUseModel.load(path)
        assert_finite("model durations", [s.duration for s in model.segments])
    elif command == "plan":
        from tooluse.plan import Plan

        plan = Plan.from_parquet(path)
        assert_finite("plan.times", plan.times)
        for arm, a in plan.arms.items():
            assert_finite(f"plan.{arm}", a)
    elif command == "import":
        from tooluse.demo import load_demonstration

        demo = load_demonstration(path)
        for arm in ("left", "right"):
            assert_finite(f"demo.{arm}", demo.arms[arm])


@fuzz_settings(75)
@given(args=argv())
def test_cli(files: dict[str, Path], bag: Path, args: list[str]) -> None:
    count("cli argv")
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        _sandbox(root, files, bag, with_bag=args[0] == "import")
        before = snapshot(root)
        code, _, err = run_cli_in(root, args)
        assert_cli_contract(args, code, err)
        after = snapshot(root)
        if code == 0:
            out = args[args.index("-o") + 1] if "-o" in args[:-1] else None
            target = (root / out).resolve() if out else None
            kept = {k: v for k, v in before.items()
                    if target is None or (root / k).resolve() != target}
            assert_unchanged(kept, after)
            if target is not None and "--help" not in args:
                _check_output(args[0], target)
        else:
            assert_unchanged(before, after)


@fuzz_settings(50)
@given(data=st.data(), command=st.sampled_from(["inspect", "plan", "plan-dt"]))
def test_cli_on_mutated_model_files(files: dict[str, Path], data: Any, command: str) -> None:
    """``tooluse inspect`` / ``plan`` on a model file mutated field by field or byte by byte."""
    count("cli mutated model file")
    import json

    from fuzz_json import _paths, mutated_json

    doc = json.loads(files["model"].read_text())
    text = data.draw(mutated_json(doc, _paths(doc)))
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        (root / "model.json").write_text(text, encoding="utf-8", errors="surrogatepass")
        before = snapshot(root)
        args = (["inspect", str(root / "model.json")] if command == "inspect" else
                ["plan", str(root / "model.json"), "--action-point", "0.72", "0", "-0.05",
                 "-o", str(root / "p.parquet")]
                + (["--dt", "0.05"] if command == "plan-dt" else []))
        code, _, err = run_cli(args)
        assert_cli_contract(args, code, err)
        if code == 0 and command != "inspect":
            _check_output("plan", root / "p.parquet")
        elif code != 0:
            assert_unchanged(before, snapshot(root))
