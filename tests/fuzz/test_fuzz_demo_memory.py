"""Fuzz demonstrations built in memory (``Demonstration`` / ``ArmRecording`` given mutated
arrays), and the library writers given awkward output paths. A demonstration is either
refused with a ToolUseError or learns (or refuses to learn) with no NaN in the model or its
plan; a writer either writes or raises a ToolUseError, leaving every file it did not own
unchanged."""

from __future__ import annotations

import dataclasses
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from fuzz_helpers import (
    assert_finite,
    assert_unchanged,
    count,
    fuzz_settings,
    junk,
    library_call,
    snapshot,
    weird_floats,
)
from hypothesis import given
from hypothesis import strategies as st

ARM_FIELDS = ("positions", "quaternions", "gripper", "gripper_command", "activation")
DEMO_FIELDS = ("times", "action_point_positions", "action_point_quaternions", "tool",
               "tool_arm", "source", "metadata", "joint_names", "joint_positions")


def _variant(draw: Any, value: Any) -> Any:
    """``value`` (an array or a scalar field) changed in one way."""
    kind = draw(st.sampled_from(["nan", "scale", "shape", "dtype", "junk", "short", "list",
                                 "sign", "same"]))
    if not isinstance(value, np.ndarray):
        return draw(junk) if kind != "same" else value
    arr = value.copy()
    if kind == "nan" and arr.dtype.kind == "f" and arr.size:
        arr.flat[draw(st.integers(0, arr.size - 1))] = draw(st.sampled_from(
            [np.nan, np.inf, -np.inf, 1e300]))
        return arr
    if kind == "scale" and arr.dtype.kind == "f":
        return arr * 10.0 ** draw(st.integers(-300, 300))
    if kind == "shape":
        return draw(st.sampled_from([arr[:, None] if arr.ndim == 1 else arr[:, :-1],
                                     arr.ravel(), arr[None]]))
    if kind == "dtype":
        return draw(st.sampled_from([arr.astype(str), arr.astype(object), arr.astype(complex),
                                     arr.astype(np.float32), arr.astype(bool)]))
    if kind == "short":
        return arr[: draw(st.integers(0, max(len(arr) - 1, 0)))]
    if kind == "list":
        return arr.tolist()
    if kind == "sign" and arr.dtype.kind == "f":
        return -arr
    if kind == "junk":
        return draw(junk)
    return arr


@fuzz_settings(120)
@given(data=st.data(), learn=st.booleans())
def test_demonstrations_in_memory(demo: Any, data: Any, learn: bool) -> None:
    count("demo in memory")
    from tooluse.demo import ArmRecording, Demonstration
    from tooluse.model import ToolUseModel

    arms = dict(demo.arms)
    fields: dict[str, Any] = {}
    for _ in range(data.draw(st.integers(1, 2))):
        if data.draw(st.booleans()):
            arm = data.draw(st.sampled_from(["left", "right"]))
            name = data.draw(st.sampled_from(ARM_FIELDS))
            rec = arms[arm]
            changed = {f.name: getattr(rec, f.name) for f in dataclasses.fields(rec)}
            changed[name] = _variant(data.draw, getattr(rec, name))
            new_arm, err = library_call(lambda: ArmRecording(**changed))  # noqa: B023
            if err is not None:
                return
            arms[arm] = new_arm
        else:
            name = data.draw(st.sampled_from(DEMO_FIELDS))
            value = _variant(data.draw, getattr(demo, name))
            fields[name] = value
    kwargs = {f.name: getattr(demo, f.name) for f in dataclasses.fields(demo) if f.init}
    kwargs.update(fields, arms=arms)
    made, err = library_call(lambda: Demonstration(**kwargs))
    if err is None:
        assert_finite("demo.times", made.times)
        for arm in ("left", "right"):
            assert_finite(f"demo.{arm}", made.arms[arm])
        if learn:
            model, err = library_call(lambda: ToolUseModel.learn(made, n_basis=20))
            if err is None:
                plan, err = library_call(lambda: model.plan(made.action_point()))
                if err is None:
                    for arm, a in plan.arms.items():
                        assert_finite(f"plan.{arm}", a)


out_names = st.one_of(
    st.sampled_from(["out", "adir", "afile", "afile/x", "nodir/x", "", ".", "dangling",
                     "link", "x" * 300, "adir/", "out.json", "out.parquet", "out.csv"]),
    st.text(alphabet=st.characters(blacklist_categories=["Cs"]), min_size=1, max_size=12)
    .filter(lambda s: "\x00" not in s and not s.startswith("/")),
)


@fuzz_settings(120)
@given(name=out_names, writer=st.sampled_from(["model", "plan", "demo-parquet", "demo-csv"]))
def test_writers_and_output_paths(demo: Any, model: Any, name: str, writer: str) -> None:
    count("library writer output path")
    plan = _plan(model, demo)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        (root / "afile").write_text("keep me\n")
        (root / "adir").mkdir()
        (root / "adir" / "inside").write_text("keep me too\n")
        (root / "dangling").symlink_to(root / "nowhere" / "x")
        (root / "link").symlink_to(root / "afile")
        before = snapshot(root)
        target = root / name if name else Path(name)
        write = {
            "model": lambda: model.save(target),
            "plan": lambda: plan.to_parquet(target),
            "demo-parquet": lambda: demo.to_parquet(target),
            "demo-csv": lambda: demo.to_csv(target),
        }[writer]
        cwd = os.getcwd()
        os.chdir(root)
        try:
            written, err = library_call(write)
        finally:
            os.chdir(cwd)
        after = snapshot(root)
        if err is None:
            resolved = Path(written).resolve()
            kept = {k: v for k, v in before.items() if (root / k).resolve() != resolved}
            assert_unchanged(kept, after)
        else:
            assert_unchanged(before, after)
            leftovers = set(after) - set(before)
            assert not leftovers, f"a failed write left {sorted(leftovers)}"


_PLANS: dict[int, Any] = {}


def _plan(model: Any, demo: Any) -> Any:
    key = id(model)
    if key not in _PLANS:
        _PLANS[key] = model.plan(demo.action_point())
    return _PLANS[key]


__all__ = ["weird_floats"]
