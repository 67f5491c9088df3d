"""A loaded model is checked as strictly as a freshly learned one (issue 11): NaN, inf,
nonsense durations, wrong types and missing keys are a FileFormatError naming the field."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tooluse.cli import main
from tooluse.errors import FileFormatError, ToolUseError
from tooluse.model import ToolUseModel
from tooluse.synthetic import synthetic_demo


@pytest.fixture(scope="module")
def model_dict() -> dict[str, Any]:
    return ToolUseModel.learn(synthetic_demo("drill").demo).to_dict()


def _motion(data: dict[str, Any]) -> int:
    return next(i for i, s in enumerate(data["segments"]) if s["kind"] == "motion"
                and i >= 2)


def _set(path: str, value: Any) -> Callable[[dict[str, Any]], str]:
    """An edit that sets ``path`` (``segments[M]`` = a motion segment) to ``value``."""

    def edit(data: dict[str, Any]) -> str:
        real = path.replace("[M]", f"[{_motion(data)}]")
        keys = real.replace("]", "").replace("[", ".").split(".")
        node: Any = data
        for k in keys[:-1]:
            node = node[int(k)] if k.isdigit() else node[k]
        last = keys[-1]
        if value is KeyError:
            del node[last]
        elif callable(value):
            node[int(last) if last.isdigit() else last] = value(node[last])
        else:
            node[int(last) if last.isdigit() else last] = value
        return real

    return edit


NAN = float("nan")
CASES = {
    "duration NaN": ("segments[M].duration", NAN),
    "duration inf": ("segments[M].duration", float("inf")),
    "duration 1e9": ("segments[M].duration", 1e9),
    "duration negative": ("segments[M].duration", -1.0),
    "gripper NaN": ("segments[M].gripper_command", NAN),
    "gripper 5": ("segments[M].gripper_command", 5.0),
    "dmp start NaN": ("segments[M].dmp.position.learned.start", [NAN, 0.0, 0.0]),
    "dmp goal inf": ("segments[M].dmp.position.learned.goal", [0.0, float("inf"), 0.0]),
    "dmp weights NaN": ("segments[M].dmp.position.learned.weights",
                        lambda w: [[NAN] * 3, *w[1:]]),
    "orientation weights": ("segments[M].dmp.orientation.learned.weights", "abc"),
    "learned duration 0": ("segments[M].dmp.position.learned.duration", 0.0),
    "learned duration negative": ("segments[M].dmp.position.learned.duration", -2.0),
    "learned dt string": ("segments[M].dmp.position.learned.dt", "0.01"),
    "n_basis huge": ("segments[M].dmp.position.params.n_basis", 10**7),
    "n_basis bool": ("segments[M].dmp.position.params.n_basis", True),
    "K negative": ("segments[M].dmp.position.params.K", -5.0),
    "goal quaternion": ("segments[M].dmp.orientation.learned.goal_quaternion_xyzw", [0, 0, 0, 2]),
    "segment start pose": ("segments[M].start", "left"),
    "segment position": ("segments[M].start.position", [1.0, 2.0]),
    "missing dmp key": ("segments[M].dmp.position.learned.weights", KeyError),
    "missing label": ("segments[M].label", KeyError),
    "segments not a list": ("segments", "mp0"),
    "segments empty": ("segments", []),
    "segment not an object": ("segments[M]", 3),
    "arm": ("segments[M].arm", "middle"),
    "kind": ("segments[M].kind", 7),
    "frame": ("segments[M].frame", "world"),
    "index float": ("segments[M].index", 1.5),
    "action point": ("action_point", [0.7, 0.0, 0.0]),
    "action point quaternion": ("action_point.quaternion_xyzw", [1, 1, 1, 1]),
    "start poses": ("start_poses", None),
    "initial gripper": ("initial_gripper.left", "open"),
    "tool": ("tool", ["drill"]),
    "metadata": ("metadata", "notes"),
    "joints": ("segments[M].joints", [[0.0] * 6]),
    "follow distance": ("segments[M].follow", {"start": None}),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_bad_field_is_named(
    model_dict: dict[str, Any], tmp_path: Path, case: str
) -> None:
    path, value = CASES[case]
    data = json.loads(json.dumps(model_dict))
    real = _set(path, value)(data)
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(data))
    with pytest.raises(ToolUseError) as exc:
        ToolUseModel.load(f)
    message = str(exc.value)
    assert isinstance(exc.value, FileFormatError), message
    assert "\n" not in message and str(f) in message
    field = real.split(".")[0] if case in ("start poses",) else real
    assert field.split("[")[0] in message, message
    if "[" in real:
        assert real.split(".")[0] in message, message


def test_the_message_names_the_whole_path(model_dict: dict[str, Any], tmp_path: Path) -> None:
    data = json.loads(json.dumps(model_dict))
    k = _motion(data)
    data["segments"][k]["dmp"]["position"]["learned"]["weights"][4][1] = NAN
    f = tmp_path / "nan.json"
    f.write_text(json.dumps(data))
    with pytest.raises(FileFormatError, match=rf"segments\[{k}\]\.dmp\.position\.learned\."
                                              r"weights has a non-finite value nan"):
        ToolUseModel.load(f)


def test_a_valid_file_still_loads_the_same(model_dict: dict[str, Any], tmp_path: Path) -> None:
    f = tmp_path / "ok.json"
    f.write_text(json.dumps(model_dict))
    m = ToolUseModel.load(f)
    assert m.to_dict() == model_dict
    p = synthetic_demo("drill").demo.action_point()
    ref = ToolUseModel.from_dict(model_dict).plan(p)
    np.testing.assert_array_equal(m.plan(p).arms["right"].positions, ref.arms["right"].positions)


@pytest.mark.parametrize(
    "text",
    ["[" * 100_000 + "]" * 100_000,
     '{"kind": "model", "schema_version": ' + "9" * 5000 + "}",
     '{"kind": "model", "schema_version": 2, "x": ' + "[" * 100_000 + "}",
     "\xff\xfe garbage", ""],
)
def test_hostile_json_is_a_file_format_error(tmp_path: Path, text: str) -> None:
    f = tmp_path / "hostile.json"
    f.write_bytes(text.encode("utf-8", "surrogateescape") if text.isascii() else
                  text.encode("latin-1"))
    with pytest.raises(FileFormatError) as exc:
        ToolUseModel.load(f)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize("case", ["dmp weights NaN", "learned duration 0", "tool"])
def test_inspect_and_plan_on_a_bad_model_are_exit_2(
    model_dict: dict[str, Any], tmp_path: Path, capsys: pytest.CaptureFixture[str], case: str
) -> None:
    data = json.loads(json.dumps(model_dict))
    _set(*CASES[case])(data)
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(data))
    for args in (["inspect", str(f)],
                 ["plan", str(f), "--action-point", "0.72", "0", "-0.05", "-o",
                  str(tmp_path / "p.parquet")]):
        with pytest.raises(SystemExit) as exc:
            main(args)
        err = capsys.readouterr().err
        assert exc.value.code == 2 and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "p.parquet").exists()


def test_deep_json_in_inspect_is_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "deep.json"
    f.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(SystemExit) as exc:
        main(["inspect", str(f)])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1
