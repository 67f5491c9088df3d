"""Fuzz the human teacher's config file (``--teacher-config``) and the teacher options.

A config either loads as parameters a human demonstration can be drawn with (finite
poses, the intended activations) or is a one-line ToolUseError; the CLI either accepts the
options or exits 2 with one line, leaving every file as it was."""

from __future__ import annotations

import math
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from fuzz_helpers import (
    assert_cli_contract,
    assert_unchanged,
    count,
    fuzz_settings,
    library_call,
    mostly,
    run_cli,
    snapshot,
)
from hypothesis import given
from hypothesis import strategies as st

from tooluse.sim.human_teacher import (
    LEVELS,
    PARAMETERS,
    human_script_demonstration,
    load_teacher_config,
)
from tooluse.sim.teacher import seen_action_point

KEYS = sorted(PARAMETERS)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f'"{k}" = {_toml_value(x)}' for k, x in v.items()) + "}"
    raise AssertionError(v)


def _valid_value(key: str) -> st.SearchStrategy[Any]:
    info = PARAMETERS[key]
    if info.kind == "count":
        return st.integers(int(info.lo), int(info.hi))
    num = st.floats(info.lo, info.hi)
    if info.kind == "range":
        return st.tuples(num, num).map(lambda p: sorted(p))
    return num


_scalar = st.one_of(st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True),
                    st.booleans(), st.text(max_size=8))
_bad_value = st.one_of(
    _scalar,
    st.lists(_scalar, max_size=4),
    st.recursive(st.lists(st.floats(-1, 1), max_size=2),
                 lambda inner: st.lists(inner, max_size=2), max_leaves=6),
    st.dictionaries(st.sampled_from(["a", "b"]), st.integers(0, 3), max_size=2),
)


@st.composite
def configs(draw: Any) -> str:
    lines = []
    if draw(st.booleans()):
        level = draw(mostly(st.sampled_from(LEVELS), st.text(max_size=6)))
        lines.append(f"level = {_toml_value(level)}")
    keys = draw(st.lists(mostly(st.sampled_from(KEYS), st.sampled_from(["bogus", "Speed", "x"]),
                                0.95), max_size=5, unique=True))
    for key in keys:
        value = draw(mostly(_valid_value(key), _bad_value, 0.8)) if key in PARAMETERS else 1
        lines.append(f"{key} = {_toml_value(value)}")
    return "\n".join(lines) + "\n"


def _check_params(params: Any) -> None:
    for name in PARAMETERS:
        v = getattr(params, name)
        values = v if isinstance(v, tuple) else (v,)
        assert all(math.isfinite(float(x)) for x in values), name


@fuzz_settings(200)
@given(text=configs())
def test_config_files(text: str) -> None:
    count("teacher config")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "teacher.toml"
        path.write_text(text, encoding="utf-8")
        params, err = library_call(lambda: load_teacher_config(path))
    if err is None:
        _check_params(params)


@fuzz_settings(100)
@given(base=configs(), cut=st.integers(0, 400), flips=st.lists(
    st.tuples(st.integers(0, 400), st.integers(0, 255)), max_size=4))
def test_config_bytes(base: str, cut: int, flips: list[tuple[int, int]]) -> None:
    count("teacher config bytes")
    raw = bytearray(base.encode())[:max(cut, 1)]
    for pos, byte in flips:
        if raw:
            raw[pos % len(raw)] = byte
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "teacher.toml"
        path.write_bytes(bytes(raw))
        params, err = library_call(lambda: load_teacher_config(path))
    if err is None:
        _check_params(params)


@fuzz_settings(25)
@given(text=configs().filter(lambda t: "bogus" not in t), seed=st.integers(0, 2**31))
def test_accepted_configs_draw_demonstrations(text: str, seed: int) -> None:
    count("teacher config draw")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "teacher.toml"
        path.write_text(text, encoding="utf-8")
        params, err = library_call(lambda: load_teacher_config(path))
    if err is not None:
        return
    demo, err = library_call(lambda: human_script_demonstration(
        "tacker", seen_action_point("tacker"), seed=seed, params=params))
    assert err is None, err
    for arm, rec in demo.arms.items():
        assert np.all(np.isfinite(rec.positions)), arm
        assert rec.activation.any(), arm


_teacher = st.one_of(st.sampled_from(["scripted", "human"]), st.text(max_size=6))
_level = st.one_of(st.none(), st.sampled_from([*LEVELS, "medium", ""]))


@fuzz_settings(60)
@given(teacher=_teacher, level=_level, config=st.one_of(st.none(), configs()),
       seed=st.integers(-5, 10**6), speed=st.sampled_from(["1", "1.0", "2", "nan"]))
def test_cli_teacher_options(teacher: str, level: str | None, config: str | None, seed: int,
                             speed: str) -> None:
    """``sim teach`` parses and validates the teacher options before anything is taught;
    the output path is an existing folder so that an accepted set ends in the output-path
    error (no simulation), with nothing written."""
    count("cli teacher options")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        (folder / "keep.txt").write_text("x")
        argv = ["sim", "teach", "--tool", "drill", "-o", str(folder), "--teacher", teacher,
                "--seed", str(seed), "--speed", speed]
        if level is not None:
            argv += ["--level", level]
        if config is not None:
            cfg = folder / "t.toml"
            cfg.write_text(config, encoding="utf-8")
            argv += ["--teacher-config", str(cfg)]
        before = snapshot(folder)
        code, _, stderr = run_cli(argv)
        assert_cli_contract(argv, code, stderr)
        assert code == 2  # the folder as -o, at the latest
        assert_unchanged(before, snapshot(folder))
