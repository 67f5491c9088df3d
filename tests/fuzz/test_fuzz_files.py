"""Fuzz the file readers: model JSON, plan and demonstration Parquet, demonstration CSV,
mutated field by field (wrong types, NaN, huge or deep values, missing keys) and byte by byte
(cut, bit flips). A reader either returns something usable with no NaN in it (a model that
plans, a plan, a demonstration that learns) or raises a ToolUseError with one line."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path
from typing import Any

from fuzz_helpers import (
    assert_finite,
    count,
    fuzz_settings,
    junk,
    library_call,
    mostly,
)
from fuzz_json import _paths, mutated_json
from fuzz_parquet import _parquet_parts, _write_table, mutated_parquet
from hypothesis import given
from hypothesis import strategies as st


def _model_doc(files: dict[str, Path]) -> tuple[Any, list[tuple[Any, ...]]]:
    doc = json.loads(files["model"].read_text())
    return doc, _paths(doc)


@fuzz_settings(300)
@given(data=st.data())
def test_model_files(files: dict[str, Path], demo: Any, data: Any) -> None:
    count("model file")
    from tooluse.model import ToolUseModel

    doc, paths = _model_doc(files)
    text = data.draw(mutated_json(doc, paths))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "model.json"
        path.write_text(text, encoding="utf-8", errors="surrogatepass")
        model, err = library_call(lambda: ToolUseModel.load(path))
        if err is None:
            assert_finite("model.segments", [s.duration for s in model.segments])
            plan, err = library_call(lambda: model.plan(demo.action_point()))
            if err is None:
                for arm, a in plan.arms.items():
                    assert_finite(f"plan.{arm}", a)


@fuzz_settings(150)
@given(data=st.data())
def test_plan_files(files: dict[str, Path], data: Any) -> None:
    count("plan file")
    from tooluse.plan import Plan

    table, header = _parquet_parts(files["plan"])
    mutated = data.draw(mutated_parquet(table, header))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "plan.parquet"
        _write_table(mutated, path)
        plan, err = library_call(lambda: Plan.from_parquet(path))
        if err is None:
            assert_finite("plan.times", plan.times)
            for arm, a in plan.arms.items():
                assert_finite(f"plan.{arm}", a)


@fuzz_settings(120)
@given(data=st.data(), learn=mostly(st.just(False), st.just(True), 0.8))
def test_demo_parquet_files(files: dict[str, Path], data: Any, learn: bool) -> None:
    count("demo parquet file")
    from tooluse.demo import load_demonstration
    from tooluse.model import ToolUseModel

    table, header = _parquet_parts(files["demo"])
    mutated = data.draw(mutated_parquet(table, header))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "demo.parquet"
        _write_table(mutated, path)
        demo, err = library_call(lambda: load_demonstration(path))
        if err is None:
            assert_finite("demo.times", demo.times)
            for arm in ("left", "right"):
                assert_finite(f"demo.{arm}", demo.arms[arm])
            if learn:
                model, err = library_call(lambda: ToolUseModel.learn(demo, n_basis=20))
                if err is None:
                    plan, err = library_call(lambda: model.plan(demo.action_point()))
                    if err is None:
                        assert_finite("plan", plan.arms["left"])


@st.composite
def mutated_csv(draw: Any, text: str) -> str:
    lines = text.splitlines()
    kind = draw(st.sampled_from(["cell", "cell", "drop-line", "header", "cut", "raw", "column"]))
    if kind == "cell":
        for _ in range(draw(st.integers(1, 3))):
            i = draw(st.integers(1, len(lines) - 1))
            cells = lines[i].split(",")
            j = draw(st.integers(0, len(cells) - 1))
            cells[j] = draw(st.sampled_from(["", "nan", "inf", "-inf", "abc", "1e400", "1e-400",
                                             "True", "[1]", '"x"', "0x10", "1,2", "9" * 400]))
            lines[i] = ",".join(cells)
    elif kind == "drop-line":
        del lines[draw(st.integers(0, len(lines) - 1))]
    elif kind == "header":
        cells = lines[0].split(",")
        j = draw(st.integers(0, len(cells) - 1))
        cells[j] = draw(st.sampled_from(["", cells[(j + 1) % len(cells)], "time", "x y", "é"]))
        lines[0] = ",".join(cells)
    elif kind == "cut":
        return text[: draw(st.integers(0, len(text)))]
    elif kind == "raw":
        return draw(st.sampled_from(["", "\n", "time\n", lines[0] + "\n", "\x00\x01", "a,b\n1\n"]))
    else:
        j = draw(st.integers(0, len(lines[0].split(",")) - 1))
        lines = [",".join(c for k, c in enumerate(line.split(",")) if k != j) for line in lines]
    return "\n".join(lines) + "\n"


@fuzz_settings(100)
@given(data=st.data(), tool=mostly(st.just("drill"), junk), arm=mostly(st.just("right"), junk))
def test_demo_csv_files(files: dict[str, Path], data: Any, tool: Any, arm: Any) -> None:
    count("demo csv file")
    from tooluse.demo import load_demonstration

    text = files["csv"].read_text()
    # a short recording keeps each case cheap: the first 150 samples and the header
    text = "\n".join(text.splitlines()[:151]) + "\n"
    mutated = data.draw(mutated_csv(text))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "demo.csv"
        path.write_text(mutated, encoding="utf-8", errors="surrogatepass")
        demo, err = library_call(lambda: load_demonstration(path, tool=tool, tool_arm=arm))
        if err is None:
            assert_finite("demo.times", demo.times)
            for a in ("left", "right"):
                assert_finite(f"demo.{a}", demo.arms[a])
