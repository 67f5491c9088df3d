"""Fuzz ``tooluse experiment`` (every option), ``run_protocol``, ``ExecutorOptions`` /
``parse_overrides`` and ``ToolUseModel.learn`` with junk lists.

The contract of the experiment: every case is refused (exit 2 and one line; a
ToolUseError from the library) with nothing written, or it is accepted -- and then it
reaches the work (the teaching, the runs, the report: ``experiment._run_checked``) with
arguments that are all inside their documented bounds, nothing written before. So the
fuzz is cheap: ``_run_checked`` is replaced by a stub that records what reached it, and
the teacher, the demonstration jobs and the run pool by stubs that fail the test (no
refusal may come after teaching started)."""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any
from unittest import mock

import pytest
from fuzz_helpers import (
    assert_cli_contract,
    assert_finite,
    count,
    fuzz_settings,
    junk,
    junk_scalars,
    library_call,
    mostly,
    run_cli,
    weird_floats,
    weird_ints,
)
from hypothesis import event, given
from hypothesis import strategies as st

import tooluse.experiment as experiment
from tooluse._schema import TOOLS
from tooluse.experiment.arguments import (
    BACKENDS,
    BASELINES,
    LOOKS,
    MAX_SEED,
    PROTOCOLS,
    ProtocolArguments,
    max_workers,
)
from tooluse.experiment.scenarios import PERCEPTION_MODES, ExtendedDesign, config_ids
from tooluse.experiment.trial import EXECUTIONS
from tooluse.sim.executor import OPTION_RANGES, ExecutorOptions, check_option, parse_overrides
from tooluse.sim.teach_many import MAX_DEMOS

STAPLER = Path(__file__).parents[1] / "sim" / "data" / "stapler.toml"


class Reached(BaseException):
    """Accepted: the checked arguments reached the work (not caught by the CLI)."""

    def __init__(self, checked: ProtocolArguments) -> None:
        super().__init__("reached the work")
        self.checked = checked


def _fail(*_: Any, **__: Any) -> Any:
    raise AssertionError("work started before every argument was checked")


@contextlib.contextmanager
def no_work() -> Iterator[None]:
    def stub(checked: ProtocolArguments, console: Any = None) -> Any:
        raise Reached(checked)

    with contextlib.ExitStack() as stack:
        stack.enter_context(mock.patch.object(experiment, "_run_checked", stub))
        for name in ("prepare_demonstrations", "demonstration_jobs", "run_experiment"):
            stack.enter_context(mock.patch.object(experiment, name, _fail))
        stack.enter_context(mock.patch("tooluse.sim.teacher.teach", _fail))
        stack.enter_context(mock.patch("tooluse.sim.teach_many.teach_many_to", _fail))
        yield


def _tree(root: Path) -> dict[str, bytes | None]:
    """Every entry under ``root`` (folders too: a refused command makes none)."""
    out: dict[str, bytes | None] = {}
    for p in sorted(root.rglob("*")):
        rel = str(p.relative_to(root))
        out[rel] = p.read_bytes() if p.is_file() and not p.is_symlink() else None
    return out


def assert_in_bounds(a: ProtocolArguments) -> None:
    """What reached the work is inside every documented bound."""
    assert a.protocol in PROTOCOLS and a.baseline in BASELINES and a.backend in BACKENDS
    assert a.tools and len(set(a.tools)) == len(a.tools)
    assert all(t in TOOLS or t in a.tool_specs for t in a.tools)
    assert isinstance(a.master_seed, int) and 0 <= a.master_seed <= MAX_SEED
    assert a.workers is None or 1 <= a.workers <= max_workers(a.backend)
    assert isinstance(a.demos, int) and 1 <= a.demos <= MAX_DEMOS
    assert a.look in LOOKS and a.execution in EXECUTIONS
    assert a.perception is None or a.perception in PERCEPTION_MODES
    assert a.design is None or (a.protocol == "extended" and isinstance(a.design, ExtendedDesign))
    if a.configs is not None:
        valid = set(config_ids(a.protocol, a.design))
        assert a.configs and set(a.configs) <= valid and len(set(a.configs)) == len(a.configs)
    assert a.ray_address is None or a.backend == "ray"
    opt = ExecutorOptions.for_execution(a.execution, **dict(a.overrides))
    for name, value in dataclasses_items(opt):
        assert check_option(name, name, value) == value
    for flag in (a.timelines, a.video, a.progress, a.rrd):
        assert isinstance(flag, bool)


def dataclasses_items(opt: ExecutorOptions) -> list[tuple[str, Any]]:
    import dataclasses

    return [(f.name, getattr(opt, f.name)) for f in dataclasses.fields(opt)]


# ------------------------------------------------------------------ the command line
numbers = st.sampled_from(["0", "1", "2", "3", "-1", "50", "51", "256", "1000000",
                           "1000000000", "4294967295", "4294967296", "99999999999999999999999",
                           "1e9", "nan", "inf", "abc", "", "0x10", "1.5", "-0"])
floats = st.sampled_from(["0", "-1", "1e-9", "0.005", "0.05", "1.5", "100", "250", "99", "500",
                          "501", "1e400", "nan", "inf", "-inf", "abc", "", "1e308", "3.2",
                          "true", "10" * 3000])
choice_values = st.sampled_from([c for r in OPTION_RANGES.values() for c in r.choices]
                                + ["true", "false", "True", "yes", "", "x", "none"])
option_names = st.sampled_from([*OPTION_RANGES, "bogus", "", "control rate", "CONTROL_RATE"])


def _valid_value(name: str) -> st.SearchStrategy[str]:
    """Text of a value inside the range of the field ``name``."""
    r = OPTION_RANGES[name]
    if r.kind in ("choice", "bool"):
        return st.sampled_from(r.choices or ("true", "false"))
    if r.kind == "rate":
        return st.sampled_from(["500", "250", "125", "100", "50"])
    if r.kind == "int":
        return st.integers(int(r.low), int(r.high)).map(str)
    return st.floats(r.low, r.high, exclude_min=r.low_open).map(repr)


settable = [n for n, r in OPTION_RANGES.items() if r.kind != "margins"]


@st.composite
def executor_option(draw: Any, good: bool = False) -> str:
    if good:
        name = draw(st.sampled_from(settable))
        return f"{name}={draw(_valid_value(name))}"
    name = draw(option_names)
    kind = OPTION_RANGES[name].kind if name in OPTION_RANGES else "float"
    value = draw(choice_values if kind in ("choice", "bool") and draw(st.booleans())
                 else floats)
    return draw(st.sampled_from([f"{name}={value}", f" {name} = {value} ", name, f"={value}"]))


def _opt(name: str, values: st.SearchStrategy[str], p: int = 35) -> st.SearchStrategy[list[str]]:
    return st.integers(0, 99).flatmap(
        lambda k: values.map(lambda v: [name, v]) if k < p else st.just([]))


@st.composite
def argv(draw: Any) -> list[str]:
    """``tooluse experiment`` argument lists: about half with every option drawn mostly valid
    (so that accepted runs are common), half mostly junk."""
    good = draw(st.booleans())
    q = 0.97 if good else 0.6

    def pick(valid: list[str], bad: list[str] | st.SearchStrategy[str]) -> Any:
        junk_values = bad if isinstance(bad, st.SearchStrategy) else st.sampled_from(bad)
        return mostly(st.sampled_from(valid), junk_values, q)

    protocol = draw(pick(["paper", "extended"], ["x", "", "Paper"]))
    args = ["experiment", "--no-progress", "--protocol", protocol]
    args += ["--results", draw(pick(["r", "adir", "adir/r", "nodir/deeper/r"],
                                    ["", ".", "afile", "afile/r", "dangling", "x" * 300]))]
    args += draw(_opt("--tools", pick(["drill", "drill,tacker", "glue-pen, drill", "stapler"],
                                      ["x", ",", "drill,drill", "Drill", "", "drill,",
                                       "a" * 100]), 50))
    if "stapler" in args or draw(st.integers(0, 3)) == 0:
        for _ in range(draw(st.integers(1, 2)) if not good else 1):
            args += ["--tool-spec", draw(pick(["stapler.toml"],
                                              ["bad.toml", "missing.toml", "adir", ""]))]
    args += draw(_opt("--seed", pick(["0", "3", str(MAX_SEED)], numbers)))
    args += draw(_opt("--workers", pick(["0", "1", "2"], numbers)))
    backend = draw(pick(["process", "ray"], ["x", ""]))
    args += ["--backend", backend] if backend != "process" or draw(st.booleans()) else []
    if backend == "ray" or not good:
        args += draw(_opt("--ray-address", pick(["auto", "host:6379"], ["", "a b"]), 30))
    args += draw(_opt("--baseline", pick(list(BASELINES), ["dmp", "x"]), 20))
    args += draw(_opt("--trial", pick(["sim", "synthetic", "auto"], ["x"]), 30))
    configs = (["c09", "c00,c11", " c01 "] if protocol == "paper" else ["p000", "p002,p001"])
    args += draw(_opt("--configs", pick(configs, ["c99", "p000" if protocol == "paper" else "c00",
                                                  "p040", ",", "c09,c09", "c9", ""]), 50))
    if protocol == "extended" or not good:
        args += draw(_opt("--points", pick(["0", "3", "1000"], numbers), 30))
        if draw(st.integers(0, 4)) == 0:
            args.append("--nominal-only")
    for flag in ("video", "rrd", "progress"):
        if draw(st.integers(0, 4)) == 0:
            args.append(draw(st.sampled_from([f"--{flag}", f"--no-{flag}"])))
    args += draw(_opt("--perception", pick(list(PERCEPTION_MODES), ["x", "Truth"]), 25))
    args += draw(_opt("--look", pick(list(LOOKS), ["x"]), 20))
    args += draw(_opt("--execution", pick(list(EXECUTIONS), ["x", ""]), 30))
    args += draw(_opt("--demos", pick(["1", "3", "50"], numbers), 40))
    names: set[str] = set()
    for _ in range(draw(st.integers(0, 3))):
        item = draw(mostly(executor_option(good=True), executor_option(), q))
        if good and item.split("=")[0] in names:
            continue
        names.add(item.split("=")[0])
        args += ["--executor-option", item]
    if draw(st.integers(0, 29)) == 0:
        args.append(draw(st.sampled_from(["--nope", "--seed", "--help"])))
    return args


def _sandbox(root: Path) -> None:
    shutil.copyfile(STAPLER, root / "stapler.toml")
    (root / "bad.toml").write_bytes(b"name = [\xff\n")
    (root / "afile").write_text("not a directory\n")
    (root / "adir").mkdir()
    (root / "dangling").symlink_to(root / "nowhere" / "x")


@fuzz_settings(150)
@given(args=argv())
def test_experiment_cli(args: list[str]) -> None:
    count("experiment argv")
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        _sandbox(root)
        before = _tree(root)
        cwd = os.getcwd()
        os.chdir(root)
        reached = None
        try:
            with no_work():
                code, _, err = run_cli(args)
        except Reached as r:
            reached, code, err = r.checked, 0, ""
        finally:
            os.chdir(cwd)
        event("accepted" if reached is not None else
              f"exit {code}: {' '.join(err.split())[:60]}")
        assert_cli_contract(args, code, err)
        assert _tree(root) == before, f"tooluse {args} wrote before the work (or on refusal)"
        if reached is not None:
            assert_in_bounds(reached)
        elif code == 0:
            assert "--help" in args, f"tooluse {args} exited 0 without reaching the work"


# ------------------------------------------------------------------ the library call
def _junk_or(valid: st.SearchStrategy[Any], p: float = 0.8) -> st.SearchStrategy[Any]:
    return mostly(valid, junk, p)


designs = st.sampled_from([None, ExtendedDesign(), ExtendedDesign(n_points=3, n_noise_points=3,
                                                                  n_tau_points=1,
                                                                  n_moving_points=1)])
overrides = st.dictionaries(
    st.sampled_from([*OPTION_RANGES, "bogus"]),
    st.one_of(weird_floats, weird_ints, st.booleans(), st.sampled_from(
        ["none", "saturation", "joint", "demonstration", "neutral", "x", ""]),
        st.just((("body", 0.02),))),
    max_size=3,
)


@fuzz_settings(150)
@given(
    protocol=_junk_or(st.sampled_from(PROTOCOLS), 0.9),
    tools=mostly(st.lists(st.sampled_from(TOOLS), min_size=1, max_size=2, unique=True),
                 st.one_of(junk, st.lists(st.sampled_from([*TOOLS, "stapler", "x"]),
                                          max_size=3))),
    baseline=_junk_or(st.sampled_from(BASELINES)),
    tool_arm=_junk_or(st.sampled_from(["right", "left"])),
    seed=mostly(st.integers(0, MAX_SEED), junk_scalars),
    workers=mostly(st.one_of(st.none(), st.integers(1, 4)), junk_scalars),
    backend=_junk_or(st.sampled_from(BACKENDS), 0.9),
    trial=_junk_or(st.sampled_from(["sim", "synthetic", "auto"])),
    configs=_junk_or(st.one_of(st.none(), st.lists(
        st.sampled_from(["c00", "c09", "c11", "p000", "p002", "c99", ""]), max_size=3))),
    design=_junk_or(designs, 0.9),
    flags=st.lists(_junk_or(st.booleans(), 0.95), min_size=4, max_size=4),
    max_runs=mostly(st.one_of(st.none(), st.integers(0, 10)), junk_scalars),
    ray_address=mostly(st.none(), st.sampled_from(["auto", "", "a b", 3])),
    perception=_junk_or(st.one_of(st.none(), st.sampled_from(PERCEPTION_MODES))),
    look=_junk_or(st.sampled_from(LOOKS)),
    execution=_junk_or(st.sampled_from(EXECUTIONS)),
    demos=mostly(st.integers(1, 5), junk_scalars),
    executor_options=mostly(st.one_of(st.none(), overrides), junk),
    results=mostly(st.just("r"), st.sampled_from([3, None, b"r", "afile", "x" * 300, ""])),
)
def test_run_protocol(protocol: Any, tools: Any, baseline: Any, tool_arm: Any, seed: Any,
                      workers: Any, backend: Any, trial: Any, configs: Any, design: Any,
                      flags: list[Any], max_runs: Any, ray_address: Any, perception: Any,
                      look: Any, execution: Any, demos: Any, executor_options: Any,
                      results: Any) -> None:
    count("run_protocol arguments")
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        _sandbox(root)
        before = _tree(root)
        target = root / results if isinstance(results, str) and results != "" else results
        reached = None
        try:
            with no_work():
                library_call(lambda: experiment.run_protocol(
                    protocol, target, tools=tools, baseline=baseline, tool_arm=tool_arm,
                    master_seed=seed, workers=workers, backend=backend, trial=trial,
                    configs=configs, design=design, timelines=flags[0], video=flags[1],
                    progress=flags[2], rrd=flags[3], max_runs=max_runs,
                    ray_address=ray_address, perception=perception, look=look,
                    execution=execution, demos=demos, executor_options=executor_options))
        except Reached as r:
            reached = r.checked
            event("reached the work")
        assert _tree(root) == before
        if reached is not None:
            assert_in_bounds(reached)


# ------------------------------------------------------------------ executor options
@fuzz_settings(200)
@given(execution=st.sampled_from(EXECUTIONS), name=st.sampled_from([*OPTION_RANGES, "bogus"]),
       value=st.one_of(junk, weird_floats, weird_ints, st.sampled_from(
           ["none", "saturation", "joint", "neutral", "plain", "untracked", "fingers"]),
           st.lists(st.tuples(st.sampled_from(["body", "arm", "tool", "x"]), weird_floats),
                    max_size=3)))
def test_executor_options(execution: str, name: str, value: Any) -> None:
    count("executor options")
    opt, _ = library_call(lambda: ExecutorOptions.for_execution(execution, **{name: value}))
    if opt is not None:
        for field, v in dataclasses_items(opt):
            assert check_option(field, field, v) == v
            if isinstance(v, float):
                assert math.isfinite(v)


@fuzz_settings(150)
@given(items=st.one_of(st.lists(executor_option(), max_size=3), junk))
def test_parse_overrides(items: Any) -> None:
    count("parse_overrides")
    out, _ = library_call(lambda: parse_overrides(items))
    if out is not None:
        ExecutorOptions(**out)  # what parses is inside the ranges


# ------------------------------------------------------------------ learn with lists
@pytest.fixture(scope="module")
def material() -> dict[str, Any]:
    from tooluse.frames import yaw_pose
    from tooluse.segment import segment
    from tooluse.synthetic import synthetic_demo

    d0 = synthetic_demo("drill").demo
    d1 = synthetic_demo("drill", action_point=yaw_pose((0.8, 0.08, -0.04), 0.3), seed=1).demo
    dg = synthetic_demo("glue-pen", press_cycles=2).demo
    return {"demos": [d0, d1, dg], "segs": [segment(d0), segment(d1), segment(dg)]}


@fuzz_settings(120)
@given(data=st.data())
def test_learn_with_junk_lists(material: dict[str, Any], data: Any) -> None:
    count("learn lists")
    demos, segs = material["demos"], material["segs"]
    items = st.one_of(st.sampled_from(demos[:2]), st.sampled_from(demos + segs), junk_scalars)
    demo = data.draw(st.one_of(
        st.lists(mostly(st.sampled_from(demos[:2]), items, 0.8), max_size=3),
        st.lists(mostly(st.sampled_from(demos[:2]), items, 0.8), max_size=3).map(tuple),
        junk))
    n = len(demo) if isinstance(demo, list | tuple) else 1
    seg = data.draw(st.one_of(
        st.none(),
        st.lists(mostly(st.sampled_from(segs[:2]), items, 0.8), min_size=max(0, n - 1),
                 max_size=n + 1),
        st.sampled_from(segs), junk))
    model, _ = library_call(lambda: experiment_free_learn(demo, seg))
    if model is not None:
        assert_finite("model durations", [s.duration for s in model.segments])
        assert model.n_demos == n


def experiment_free_learn(demo: Any, seg: Any) -> Any:
    from tooluse.model import ToolUseModel

    return ToolUseModel.learn(demo, segmentation=seg, n_basis=10)
