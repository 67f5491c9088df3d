"""Regressions found by tests/fuzz/test_fuzz_sim_cli.py: bad values reached MuJoCo, numpy
or PIL instead of a one-line error (issue 26)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tooluse.cli import main
from tooluse.errors import ValidationError
from tooluse.model import ToolUseModel
from tooluse.synthetic import synthetic_demo


def _exit2(capsys: pytest.CaptureFixture[str], args: list[str], needle: str) -> None:
    with pytest.raises(SystemExit) as exc:
        main(args)
    err = capsys.readouterr().err
    assert exc.value.code == 2, err
    assert len(err.strip().splitlines()) == 1 and needle in err, err


def test_sim_run_negative_seed(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`sim run --seed -1` raised numpy's ValueError after building the scene."""
    ToolUseModel.learn(synthetic_demo("drill").demo).save(tmp_path / "m.json")
    _exit2(capsys, ["sim", "run", str(tmp_path / "m.json"), "--action-point", "0.72", "0",
                    "-0.05", "--seed", "-1"], "seed")


@pytest.mark.parametrize("size", [("64", "0"), ("-5", "48"), ("0", "0")])
def test_sim_render_empty_image(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                size: tuple[str, str]) -> None:
    """`sim render --height 0` crashed inside PIL while writing the PNG."""
    out = tmp_path / "f.png"
    _exit2(capsys, ["sim", "render", "-o", str(out), "--width", size[0], "--height", size[1]],
           "image")
    assert not out.exists()


def test_execute_checks_its_seed() -> None:
    from tooluse.sim.executor import execute
    from tooluse.sim.scene import build_scene

    scene = build_scene("drill", "right", None)
    model = ToolUseModel.learn(synthetic_demo("drill").demo)
    plan = model.plan(synthetic_demo("drill").demo.action_point())
    for seed in (-1, 2**70, 1.5, "0", True):
        with pytest.raises(ValidationError, match="seed"):
            execute(scene, plan, seed=seed)  # type: ignore[arg-type]


@pytest.mark.parametrize("args", [["sim", "teach", "--tool", "drill", "--seed", "-1"],
                                  ["sim", "perceive", "--seed", "-1"]])
def test_negative_seeds_of_teach_and_perceive(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                              args: list[str]) -> None:
    """`sim teach --seed -1` raised numpy's ValueError inside the teacher's script."""
    out = tmp_path / ("x.parquet" if args[1] == "teach" else "x.png")
    flag = "-o" if args[1] == "teach" else "--output"
    _exit2(capsys, [*args, flag, str(out)], "seed")
    assert not out.exists()
