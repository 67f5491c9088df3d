"""``--teacher human [--level | --teacher-config]`` on ``sim teach`` and ``experiment``."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from tooluse.demo import Demonstration
from tooluse.experiment import run_protocol
from tooluse.sim.human_teacher import preset

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "fuzz"))
from fuzz_helpers import assert_cli_contract, run_cli


def test_sim_teach_human_writes_a_human_demonstration(tmp_path: Path) -> None:
    out = tmp_path / "d.parquet"
    code, stdout, stderr = run_cli(["sim", "teach", "--tool", "glue-pen", "--teacher", "human",
                                    "--level", "low", "--seed", "2", "-o", str(out)])
    assert code == 0, stderr
    assert "human teacher (low)" in stdout and "redraw" in stdout
    demo = Demonstration.from_parquet(out)
    meta = demo.metadata["human_teacher"]
    assert meta["level"] == "low" and meta["seed"] == 2
    assert demo.metadata["monitor"]["success"]


@pytest.mark.parametrize("argv,needle", [
    (["--teacher", "robot"], "--teacher must be"),
    (["--level", "high"], "for --teacher human"),
    (["--teacher", "human", "--level", "extreme"], "--level must be one of"),
    (["--teacher", "human", "--speed", "2"], "--speed is the scripted"),
    (["--teacher", "human", "--seed", "-3"], "--seed must be >= 0"),
    (["--teacher", "human", "--teacher-config", "missing.toml"], "cannot be read"),
])
def test_sim_teach_rejects_bad_teacher_options(tmp_path: Path, argv: list[str],
                                               needle: str) -> None:
    out = tmp_path / "d.parquet"
    full = ["sim", "teach", "--tool", "drill", "-o", str(out), *argv]
    code, _, stderr = run_cli(full)
    assert code == 2, stderr
    assert needle in stderr
    assert_cli_contract(full, code, stderr)
    assert not out.exists()


def test_sim_teach_rejects_a_bad_config_in_one_line(tmp_path: Path) -> None:
    cfg = tmp_path / "t.toml"
    cfg.write_text("pause_rate = 3\n")
    full = ["sim", "teach", "--tool", "drill", "-o", str(tmp_path / "d.parquet"),
            "--teacher", "human", "--teacher-config", str(cfg)]
    code, _, stderr = run_cli(full)
    assert code == 2 and "pause_rate must be a number in [0.0, 1.0]" in stderr
    assert_cli_contract(full, code, stderr)


def test_experiment_with_a_human_teacher_names_and_records_it(tmp_path: Path) -> None:
    cfg = tmp_path / "me.toml"
    cfg.write_text('level = "high"\npause_rate = 0.4\n')
    code, _, stderr = run_cli(["experiment", "--results", str(tmp_path), "--tools", "drill",
                               "--configs", "c09", "--trial", "synthetic", "--workers", "1",
                               "--no-progress", "--no-video", "--no-rrd", "--teacher",
                               "human", "--teacher-config", str(cfg)])
    assert code == 0, stderr
    folders = [p.name for p in tmp_path.iterdir() if p.is_dir()]
    assert len(folders) == 1 and folders[0].startswith("paper-human-custom-")
    summary = json.loads((tmp_path / folders[0] / "summary.json").read_text())
    assert "pause_rate" in json.dumps(summary)


def test_run_protocol_rows_record_the_teacher(tmp_path: Path) -> None:
    result = run_protocol("paper", tmp_path, tools=["drill"], configs=["c09"],
                          trial="synthetic", progress=False, video=False, timelines=False,
                          workers=1, teacher="human", teacher_params=preset("typical"))
    assert result.out_dir.name == "paper-human-typical"
    assert {r["teacher"] for r in result.rows} == {"human"}
    assert {r["teacher_label"] for r in result.rows} == {"typical"}
    assert json.loads(result.rows[0]["teacher_params"])["level"] == "typical"
    scripted = run_protocol("paper", tmp_path, tools=["drill"], configs=["c09"],
                            trial="synthetic", progress=False, video=False, timelines=False,
                            workers=1)
    assert scripted.out_dir.name == "paper"
    assert "teacher" not in scripted.rows[0]


def test_run_protocol_rejects_bad_teachers(tmp_path: Path) -> None:
    from tooluse.errors import ValidationError

    with pytest.raises(ValidationError, match="teacher must be"):
        run_protocol("paper", tmp_path, trial="synthetic", teacher="robot", progress=False)
    with pytest.raises(ValidationError, match="teacher_params are for"):
        run_protocol("paper", tmp_path, trial="synthetic", teacher_params=preset("low"),
                     progress=False)
    with pytest.raises(ValidationError, match="HumanTeacherParams"):
        run_protocol("paper", tmp_path, trial="synthetic", teacher="human",
                     teacher_params={"level": "low"}, progress=False)
