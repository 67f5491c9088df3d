"""``tooluse learn --robust`` and ``tooluse experiment --learn robust`` (issue 22)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from tooluse.cli import app
from tooluse.errors import ValidationError
from tooluse.experiment import run_protocol
from tooluse.synthetic import synthetic_demo

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "model"))
from human_edits import correction_at_rest, cuff_early, overshoot

runner = CliRunner()
WIDE = {"COLUMNS": "220"}


@pytest.fixture(scope="module")
def files(tmp_path_factory):  # type: ignore[no-untyped-def]
    root = tmp_path_factory.mktemp("robust")
    d = synthetic_demo("drill").demo
    human = overshoot(correction_at_rest(cuff_early(d, "mp1.before", 1.0)), "mp0")
    human.to_parquet(root / "human.parquet")
    # 1 mm of sensor noise: no basis size up to 400 reproduces it within 0.5 mm
    synthetic_demo("drill", noise=1e-3).demo.to_parquet(root / "shaky.parquet")
    return root


def test_learn_robust_shows_what_it_trimmed_merged_and_cut(files) -> None:  # type: ignore[no-untyped-def]
    out = files / "robust.json"
    r = runner.invoke(app, ["learn", str(files / "human.parquet"), "-o", str(out), "--robust"],
                      env=WIDE)
    assert r.exit_code == 0, r.output
    for col in ("basis", "trimmed s", "merged", "cut s", "(robust)"):
        assert col in r.output
    assert "mp2" not in r.output  # the correction is merged into mp1.after
    row = next(line for line in r.output.splitlines() if "mp1.before " in line)
    assert "1.3" in row  # the early cuff's still second (and the tail) trimmed
    assert json.loads(out.read_text())["metadata"]["learn"] == "robust"


def test_learn_default_adds_only_the_basis_column(files) -> None:  # type: ignore[no-untyped-def]
    r = runner.invoke(app, ["learn", str(files / "human.parquet"), "-o",
                            str(files / "plain.json")], env=WIDE)
    assert r.exit_code == 0, r.output
    assert "basis" in r.output and "mp2" in r.output
    for col in ("trimmed s", "merged", "cut s", "(robust)"):
        assert col not in r.output


def test_learn_warns_when_the_basis_misses_its_tolerance(files) -> None:  # type: ignore[no-untyped-def]
    from tooluse.demo import Demonstration
    from tooluse.model import ToolUseModel

    model = ToolUseModel.learn(Demonstration.from_parquet(files / "shaky.parquet"))
    missed = [k for k, v in model.metadata["fit"].items() if not v["tolerance_met"]]
    assert missed
    r = runner.invoke(app, ["learn", str(files / "shaky.parquet"), "-o",
                            str(files / "shaky.json"), "--strict"], env=WIDE)
    assert r.exit_code == 0, r.output  # a loose fit is warned about, never refused
    assert "missed" in r.output
    assert f"warning: {missed[0]}: the automatic basis size stopped at 400" in r.output


def test_experiment_learn_robust_goes_to_its_own_folder(tmp_path: Path) -> None:
    res = run_protocol("paper", tmp_path, tools=["glue-pen"], configs=["c00"],
                       trial="synthetic", progress=False, video=False, timelines=False,
                       learn="robust")
    assert res.out_dir.name == "paper-robust"
    assert json.loads((res.out_dir / "summary.json").read_text())["learn"] == "robust"
    plain = run_protocol("paper", tmp_path, tools=["glue-pen"], configs=["c00"],
                         trial="synthetic", progress=False, video=False, timelines=False)
    assert plain.out_dir.name == "paper"
    assert json.loads((plain.out_dir / "summary.json").read_text())["learn"] == "default"
    with pytest.raises(ValidationError, match="learn must be one of"):
        run_protocol("paper", tmp_path, trial="synthetic", learn="sturdy")


def test_the_trials_model_follows_the_learning_configuration() -> None:
    from tooluse.experiment.trial import TrialSetup, learn_config

    assert learn_config(TrialSetup()) == "default"
    assert learn_config(TrialSetup(options={"learn": "robust"})) == "robust"
    with pytest.raises(ValidationError):
        learn_config(TrialSetup(options={"learn": "x"}))
