"""Issue 26, options that ran instead of being refused: ``tooluse experiment`` and
``run_protocol`` check every argument before anything is taught, simulated or written.

Each refusal is checked to happen before the work: ``_run_checked`` (the teaching, the runs
and the report) is replaced by a stub that fails the test if it is reached."""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

import pytest

import tooluse.experiment as experiment
from tooluse.errors import OutputPathError, ValidationError
from tooluse.experiment import ExtendedDesign, run_protocol
from tooluse.experiment.arguments import MAX_SEED, MAX_WORKERS, ProtocolArguments, max_workers
from tooluse.experiment.scenarios import MAX_POINTS, config_ids
from tooluse.sim.teach_many import MAX_DEMOS

sys.path.insert(0, str(Path(__file__).parents[1] / "fuzz"))
from fuzz_helpers import run_cli

STAPLER = Path(__file__).parents[1] / "sim" / "data" / "stapler.toml"


class Reached(BaseException):
    """The checked arguments reached the work (a BaseException: the CLI does not catch it)."""

    def __init__(self, args: ProtocolArguments) -> None:
        super().__init__("reached the work")
        self.checked = args


@pytest.fixture
def no_work(monkeypatch: pytest.MonkeyPatch) -> None:
    def stub(args: ProtocolArguments, console: Any = None) -> Any:
        raise Reached(args)

    monkeypatch.setattr(experiment, "_run_checked", stub)


def _cli(tmp_path: Path, *extra: str) -> tuple[int, str]:
    results = tmp_path / "r"
    code, _, err = run_cli(["experiment", "--results", str(results), "--no-progress", *extra])
    return code, err


# ------------------------------------------------------------------ the reproducers
@pytest.mark.parametrize(("extra", "match"), [
    (["--demos", "1000000000"], "--demos must be 1 to 50"),
    (["--demos", "0"], "--demos must be 1 to 50"),
    (["--workers", "1000000"], "--workers must be 0"),
    (["--workers", "-1"], "--workers must be 0"),
    (["--configs", "c99"], "unknown configuration 'c99'.*c00, c01.*c11"),
    (["--configs", ","], "--configs ',' names nothing"),
    (["--configs", "c09,c09"], "'c09' twice"),
    (["--protocol", "extended", "--configs", "c09"], "p000..p039"),
    (["--tools", ",,"], "--tools ',,' names nothing"),
    (["--tools", "drill,drill"], "'drill' twice"),
    (["--tools", "hammer"], "pass a tool spec"),
    (["--seed", "-1"], "--seed must be 0 to 4294967295"),
    (["--seed", "99999999999999999999999"], "--seed must be"),
    (["--points", "-5", "--protocol", "extended"], "--points must be"),
    (["--points", "100000000", "--protocol", "extended"], "--points must be"),
    (["--points", "10"], "options of --protocol extended"),
    (["--nominal-only"], "options of --protocol extended"),
    (["--ray-address", "auto"], "--ray-address is for --backend ray"),
    (["--baseline", "dmp"], "baseline must be one of"),
    (["--backend", "slurm"], "backend must be one of"),
    (["--trial", "dream"], "trial must be one of"),
    (["--perception", "sonar"], "perception must be one of"),
    (["--look", "peek"], "look must be one of"),
    (["--execution", "careful"], "execution must be one of"),
    (["--executor-option", "control_rate=0"], r"control_rate must be a number in \[1, 500\] Hz"),
    (["--executor-option", "control_rate=99"], "divides the physics rate"),
    (["--executor-option", "ik_iterations=0"], r"ik_iterations must be an integer in \[1, 100\]"),
    (["--executor-option", "settle_time=-1"], r"settle_time must be a number in \[0, 60\] s"),
    (["--executor-option", "settle_time=inf"], "settle_time must be"),
    (["--executor-option", "reach_position_tolerance=-0.001"], r"in \(0, 0.1\] m"),
    (["--executor-option", "settle_orientation_tolerance=0"], r"in \(0, 3.14159\] rad"),
    (["--executor-option", "settle_joint_speed=-1"], "settle_joint_speed must be"),
    (["--executor-option", "initial_joint_noise=-0.1"], "initial_joint_noise must be"),
    (["--executor-option", "joint_limit_margin=2"], "joint_limit_margin must be"),
    (["--executor-option", "ik_iterations=" + "9" * 5000], "ik_iterations"),
    (["--executor-option", "bogus=1"], "not an ExecutorOptions field"),
])
def test_bad_options_are_refused_before_any_work(
    tmp_path: Path, no_work: None, extra: list[str], match: str
) -> None:
    import re

    code, err = _cli(tmp_path, *extra)
    assert code == 2, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert re.search(match, lines[0]), lines[0]
    assert not any(tmp_path.iterdir()), "a refused experiment wrote something"


def test_control_rate_zero_no_longer_teaches_then_divides_by_zero(tmp_path: Path) -> None:
    """The reproducer as it was (no stub): refused before the teacher runs."""
    with pytest.raises(ValidationError, match="control_rate"):
        run_protocol("paper", tmp_path / "r", tools=["drill"], configs=["c09"],
                     executor_options={"control_rate": 0}, progress=False)
    assert not (tmp_path / "r").exists()


def test_good_options_reach_the_work_resolved(tmp_path: Path, no_work: None) -> None:
    with pytest.raises(Reached) as got:
        _cli(tmp_path, "--tools", "drill, tacker", "--configs", "c09,c00", "--workers", "0",
             "--demos", "3", "--executor-option", "time_scaling=none",
             "--executor-option", "control_rate=250", "--seed", str(MAX_SEED))
    args = got.value.checked
    assert args.tools == ("drill", "tacker") and args.configs == ("c09", "c00")
    assert args.workers is None and args.demos == 3 and args.master_seed == MAX_SEED
    assert args.overrides == (("control_rate", 250.0), ("time_scaling", "none"))
    # the folder names are those of before (a resume finds its runs)
    assert args.out == tmp_path / "r" / "paper-demos-3-control_rate-250.0-time_scaling-none"
    assert not any(tmp_path.iterdir())


def test_the_limits_are_the_documented_ones() -> None:
    assert MAX_DEMOS == 50 and MAX_WORKERS == 256 and MAX_POINTS == 1000
    assert MAX_SEED == 2**32 - 1
    import os

    assert max_workers("process") == min(256, 4 * (os.cpu_count() or 1))
    assert max_workers("ray") == 256
    assert config_ids("paper") == tuple(f"c{i:02d}" for i in range(12))
    assert config_ids("extended", ExtendedDesign(n_points=3, n_noise_points=3, n_tau_points=1,
                                                 n_moving_points=1)) == ("p000", "p001", "p002")


# ------------------------------------------------------------------ the library call
GOOD: dict[str, Any] = {"tools": ["drill"], "configs": ["c09"], "trial": "synthetic",
                        "workers": 1, "progress": False}


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"protocol": 3}, "protocol must be one of"),
    ({"protocol": "Paper"}, "protocol must be one of"),
    ({"results_dir": 3}, "results_dir must be a path"),
    ({"results_dir": "x" * 300}, "results folder"),
    ({"tools": "drill"}, "tools must be a list"),
    ({"tools": []}, "tools is empty"),
    ({"tools": [3]}, "tool name"),
    ({"tools": ["drill", "drill"]}, "twice"),
    ({"baseline": None}, "baseline must be one of"),
    ({"tool_arm": "middle"}, "tool_arm"),
    ({"master_seed": -1}, "master_seed"),
    ({"master_seed": 1.5}, "master_seed"),
    ({"master_seed": True}, "master_seed"),
    ({"master_seed": 2**40}, "master_seed"),
    ({"workers": 0}, "workers"),
    ({"workers": True}, "workers"),
    ({"workers": 10**6}, "workers"),
    ({"workers": "2"}, "workers"),
    ({"backend": 3}, "backend"),
    ({"trial": 3}, "trial"),
    ({"configs": "c09"}, "configs must be a list"),
    ({"configs": []}, "selects no configuration"),
    ({"configs": ["c99"]}, "unknown configuration"),
    ({"configs": [9]}, "unknown configuration 9"),
    ({"configs": ["c09", "c09"]}, "twice"),
    ({"design": "big"}, "design must be"),
    ({"design": ExtendedDesign()}, "design .* is for the extended protocol"),
    ({"timelines": "yes"}, "timelines must be True or False"),
    ({"video": 1}, "video must be True or False"),
    ({"progress": None}, "progress must be True or False"),
    ({"rrd": "no"}, "rrd must be True or False"),
    ({"max_runs": -1}, "max_runs"),
    ({"max_runs": 2.5}, "max_runs"),
    ({"ray_address": "auto"}, "for backend='ray'"),
    ({"backend": "ray", "ray_address": "a b"}, "ray_address must be"),
    ({"backend": "ray", "ray_address": 5}, "ray_address must be"),
    ({"perception": 3}, "perception"),
    ({"look": None}, "look must be one of"),
    ({"execution": ["aware"]}, "execution must be one of"),
    ({"tool_specs": [3]}, "tool_specs must hold tool specs"),
    ({"tool_specs": "stapler.toml"}, "tool_specs must be a list"),
    ({"demos": 0}, r"demos must be an integer in \[1, 50\]"),
    ({"demos": 51}, r"demos must be an integer in \[1, 50\]"),
    ({"demos": True}, "demos must be"),
    ({"demos": "3"}, "demos must be"),
    ({"executor_options": [("control_rate", 100.0)]}, "executor_options must be a mapping"),
    ({"executor_options": {1: 2}}, "executor_options names the field 1"),
    ({"executor_options": {"control_rate": 0}}, "control_rate"),
    ({"executor_options": {"control_rate": math.nan}}, "control_rate"),
    ({"executor_options": {"ik_iterations": True}}, "ik_iterations"),
    ({"executor_options": {"settle_time": 10**400}}, "settle_time"),
    ({"executor_options": {"posture": 3}}, "posture"),
    ({"executor_options": {"time_scale": "none"}}, "not ExecutorOptions fields"),
])
def test_run_protocol_refuses_wrong_arguments_before_work(
    tmp_path: Path, no_work: None, kwargs: dict[str, Any], match: str
) -> None:
    call = {"protocol": "paper", "results_dir": tmp_path / "r", **GOOD, **kwargs}
    with pytest.raises(ValidationError, match=match) as err:
        run_protocol(call.pop("protocol"), call.pop("results_dir"), **call)
    assert "\n" not in str(err.value)
    assert not any(tmp_path.iterdir())


def test_two_tool_specs_of_one_name_are_refused(tmp_path: Path, no_work: None) -> None:
    from tooluse.sim.toolspec import load_tool_spec

    spec = load_tool_spec(STAPLER)
    text = STAPLER.read_text(encoding="utf-8")
    other = tmp_path.parent / f"{tmp_path.name}-stapler.toml"
    other.write_text(text.replace("mass = 0.25", "mass = 0.26", 1), encoding="utf-8")
    heavier = load_tool_spec(other)
    assert heavier.name == "stapler" and heavier.mass != spec.mass
    with pytest.raises(ValidationError, match="two different specs name the tool 'stapler'"):
        run_protocol("paper", tmp_path, tools=["stapler"], tool_specs=[spec, heavier],
                     trial="synthetic", progress=False)
    # the same spec twice (two copies of one file) is one tool
    with pytest.raises(Reached):
        run_protocol("paper", tmp_path, tools=["stapler"], tool_specs=[spec, spec],
                     trial="synthetic", progress=False)


def test_a_results_folder_under_a_file_is_refused(tmp_path: Path, no_work: None) -> None:
    (tmp_path / "afile").write_text("x")
    with pytest.raises(OutputPathError, match="is a file"):
        run_protocol("paper", tmp_path / "afile", **GOOD)
    (tmp_path / "r").mkdir()
    (tmp_path / "r" / "paper").write_text("x")
    with pytest.raises(OutputPathError, match="is a file"):
        run_protocol("paper", tmp_path / "r", **GOOD)


def test_an_extended_design_is_bounded_and_checked() -> None:
    with pytest.raises(ValidationError, match=r"n_points must be an integer in \[1, 1000\]"):
        ExtendedDesign(n_points=10**9)
    with pytest.raises(ValidationError, match="n_points"):
        ExtendedDesign().scaled(10**400)
    with pytest.raises(ValidationError, match="n_points"):
        ExtendedDesign(n_points=2.5)  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="noise_levels"):
        ExtendedDesign(noise_levels=((math.nan, 0.0),))
    with pytest.raises(ValidationError, match="taus"):
        ExtendedDesign(taus=(0.0,))
    with pytest.raises(ValidationError, match="move_distance"):
        ExtendedDesign(move_distance=-1.0)
    assert ExtendedDesign().nominal_only().n_points == 40


def test_the_extended_configs_follow_the_design(tmp_path: Path, no_work: None) -> None:
    design = ExtendedDesign(n_points=4, n_noise_points=4, n_tau_points=1, n_moving_points=1)
    with pytest.raises(ValidationError, match=r"p000, p001, p002, p003"):
        run_protocol("extended", tmp_path, tools=["drill"], design=design, configs=["p004"],
                     trial="synthetic", progress=False)
    with pytest.raises(Reached) as got:
        run_protocol("extended", tmp_path, tools=["drill"], design=design, configs=["p003"],
                     trial="synthetic", progress=False)
    assert got.value.checked.configs == ("p003",)


def test_compare_demos_checks_its_counts_before_teaching(tmp_path: Path) -> None:
    from tooluse.experiment.demos import compare_demos

    for counts, match in (((), "non-empty"), ((1, 1), "twice"), ((0,), "counts"),
                          ((10**9,), "counts"), ("135", "non-empty")):
        with pytest.raises(ValidationError, match=match):
            compare_demos(tmp_path / "c", counts)  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="workers"):
        compare_demos(tmp_path / "c", (1, 3), workers=10**6)
    assert not (tmp_path / "c").exists()
