"""``--perception``: truth / noise / camera run specs, perception failures, a camera run."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tooluse.errors import ValidationError
from tooluse.experiment import build_specs, run_protocol
from tooluse.experiment.scenarios import (
    ExtendedDesign,
    RunSpec,
    extended_protocol,
    paper_protocol,
)
from tooluse.experiment.stats import failure_taxonomy
from tooluse.experiment.trial import (
    FAILURE_REASONS,
    PERCEPTION_COLUMNS,
    TrialSetup,
    sim_available,
    sim_trial,
)
from tooluse.frames import Pose

HAVE_SIM, MISSING = sim_available()


def _spec(**kw: Any) -> RunSpec:
    base: dict[str, Any] = dict(
        protocol="paper", tool="drill", method="dmp", config_id="c09",
        position=(0.75, -0.08, -0.15), quaternion=(0.0, 0.0, 0.0, 1.0),
    )
    base.update(kw)
    return RunSpec(**base)


def test_paper_protocol_truth_and_camera_share_keys_and_seeds() -> None:
    truth = paper_protocol(["drill"], configs=["c00", "c09"])
    camera = paper_protocol(["drill"], configs=["c00", "c09"], perception="camera")
    assert {s.perception for s in truth} == {"truth"}
    assert {s.perception for s in camera} == {"camera"}
    assert [s.key for s in truth] == [s.key for s in camera]
    assert [s.executor_seed() for s in truth] == [s.executor_seed() for s in camera]
    # truth: the planner gets exactly the true P
    s = truth[0]
    assert np.array_equal(s.perceived_action_point().position, s.action_point.position)


def test_paper_protocol_noise_runs_the_extended_noise_levels() -> None:
    specs = paper_protocol(["glue-pen"], configs=["c09"], perception="noise")
    levels = ExtendedDesign().noise_levels
    assert len(specs) == 2 * len(levels)
    assert {(s.noise_position_sigma, s.noise_orientation_sigma) for s in specs} == set(levels)
    assert {s.perception for s in specs} == {"noise"}
    noisy = next(s for s in specs if s.noise_position_sigma > 0)
    dp, _ = noisy.perceived_action_point().distance_to(noisy.action_point)
    assert dp > 0


def test_extended_protocol_perception_modes() -> None:
    design = ExtendedDesign(n_points=3, n_noise_points=3, n_tau_points=1, n_moving_points=1)

    def seen(tool: str, arm: str) -> Pose:
        return Pose(np.array([0.75, -0.08, -0.15]), np.array([0.0, 0.0, 0.0, 1.0]))

    def conditions(perception: str) -> set[str]:
        specs = extended_protocol(["drill"], design=design, seen=seen, perception=perception)
        assert {s.perception for s in specs} == {perception}
        return {s.condition for s in specs}

    noise = conditions("noise")
    assert {"noise-0mm-0deg", "noise-2mm-1deg", "noise-5mm-2deg"} <= noise
    assert conditions("truth") == (noise - {"noise-2mm-1deg", "noise-5mm-2deg"})
    camera = conditions("camera")
    assert "camera" in camera and not any(c.startswith("noise") for c in camera)
    # the default is the existing design (noise), unchanged
    assert extended_protocol(["drill"], design=design, seen=seen) == extended_protocol(
        ["drill"], design=design, seen=seen, perception="noise"
    )


def test_build_specs_defaults_per_protocol() -> None:
    paper = build_specs("paper", ["drill"], ("sequential-joint", "dmp"), tool_arm="right",
                        master_seed=0, configs=["c09"])
    assert {s.perception for s in paper} == {"truth"}


def test_runspec_rejects_bad_perception() -> None:
    with pytest.raises(ValidationError, match="perception"):
        _spec(perception="lidar")
    with pytest.raises(ValidationError, match="perception='noise'"):
        _spec(perception="truth", noise_position_sigma=0.002)
    # unset: noise when a sigma is given, else truth
    assert _spec(noise_position_sigma=0.002).perception == "noise"
    assert _spec().perception == "truth"
    with pytest.raises(ValidationError, match="perceive_run"):
        _spec(perception="camera").perceived_action_point()


def test_runspec_row_round_trip_keeps_perception() -> None:
    spec = _spec(perception="camera")
    assert RunSpec.from_row(spec.to_row()) == spec
    legacy = _spec(perception="noise", noise_position_sigma=0.002).to_row()
    del legacy["perception"]
    assert RunSpec.from_row(legacy).perception == "noise"


def test_camera_seed_shared_by_methods_and_differs_per_configuration() -> None:
    a = _spec(perception="camera").perception_seed_sequence().generate_state(2)
    b = _spec(perception="camera", method="sequential-joint").perception_seed_sequence()
    c = _spec(perception="camera", config_id="c00").perception_seed_sequence()
    assert np.array_equal(a, b.generate_state(2))
    assert not np.array_equal(a, c.generate_state(2))


def test_perception_failure_is_a_run_failure_with_reason_perception(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A marker the camera cannot see fails the run (reason ``perception``), no crash."""
    from tooluse.experiment import perception as perception_mod
    from tooluse.experiment import trial as trial_mod
    from tooluse.perception.perceive import MarkerOccludedError

    calls: list[str] = []

    def blind(spec: RunSpec, scene: Any, *, look: str = "simulated") -> Any:
        calls.append(spec.key)
        raise MarkerOccludedError("marker 0 not detected; hidden by right_gripper")

    class NoModel:
        def plan(self, *a: Any, **k: Any) -> Any:  # pragma: no cover - must not be reached
            raise AssertionError("planned although perception failed")

    monkeypatch.setattr(perception_mod, "perceive_run", blind)
    monkeypatch.setattr(trial_mod, "learn_model", lambda spec, setup: NoModel())
    if not HAVE_SIM:
        pytest.skip(f"the simulator pieces are not all built: {MISSING}")
    spec = _spec(perception="camera")
    result = sim_trial(spec, TrialSetup())
    assert calls == [spec.key]
    assert not result.success and result.failure_reason == "perception"
    assert not any(result.stages.values())
    assert "MarkerOccludedError" in result.details["message"]
    row = result.to_row()
    assert row["failure_reason"] == "perception"
    assert all(row[c] is None for c in PERCEPTION_COLUMNS)
    assert "perception" in FAILURE_REASONS
    full = {**spec.to_row(), **row}
    assert failure_taxonomy([full], "tool", "method") == {
        ("drill", "dmp"): {"positioned:perception": 1}
    }


def test_manifest_refuses_mixing_truth_and_camera(tmp_path: Path) -> None:
    kw: dict[str, Any] = dict(tools=["drill"], configs=["c09"], trial="synthetic", workers=1,
                              progress=False, video=False, timelines=False)
    run_protocol("paper", tmp_path, **kw)
    with pytest.raises(ValidationError, match="perception"):
        run_protocol("paper", tmp_path, perception="camera", **kw)


def test_run_protocol_rejects_unknown_modes(tmp_path: Path) -> None:
    with pytest.raises(ValidationError, match="perception"):
        run_protocol("paper", tmp_path, perception="sonar", trial="synthetic", progress=False)
    with pytest.raises(ValidationError, match="look"):
        run_protocol("paper", tmp_path, look="peek", trial="synthetic", progress=False)


@pytest.mark.skipif(not HAVE_SIM, reason=f"the simulator pieces are not all built: {MISSING}")
def test_reduced_paper_protocol_with_the_camera(tmp_path: Path) -> None:
    """1 tool x 2 configurations x 2 methods, P from the head camera after a simulated
    look motion: rows carry the detected P and its error against the true P."""
    result = run_protocol("paper", tmp_path, tools=["drill"], configs=["c00", "c09"],
                          perception="camera", workers=2, progress=False, video=False,
                          timelines=False)
    rows = result.rows
    assert len(rows) == 4 and {r["perception"] for r in rows} == {"camera"}
    for r in rows:
        assert r["failure_reason"] != "perception", r["details"]
        assert 0.0 <= r["perception_position_error"] < 0.003
        assert 0.0 <= r["perception_orientation_error"] < math.radians(1.0)
        true = np.array([r["x"], r["y"], r["z"]])
        seen = np.array([r["perceived_x"], r["perceived_y"], r["perceived_z"]])
        assert np.linalg.norm(seen - true) == pytest.approx(r["perception_position_error"])
        assert '"perception_look": "simulated"' in r["details"]
        assert '"perception_look_neutral_error_m"' in r["details"]
    # both methods of a pair planned for the very same detected P
    by_pair: dict[str, set[tuple[float, ...]]] = {}
    for r in rows:
        by_pair.setdefault(r["pair_key"], set()).add(
            (r["perceived_x"], r["perceived_y"], r["perceived_z"], r["perceived_qw"])
        )
    assert all(len(v) == 1 for v in by_pair.values())
    # reproducible: the same run again, in this process, gives the identical row
    from tooluse.experiment.runner import NONDETERMINISTIC_COLUMNS, run_experiment

    one = next(r for r in rows if r["config_id"] == "c00" and r["method"] == "dmp")
    again = run_experiment([RunSpec.from_row(one)], tmp_path / "again", trial=sim_trial,
                           setup=TrialSetup(demo_dir=str(tmp_path / "paper" / "demos")),
                           workers=1, progress=False)
    keep = [k for k in one if k not in NONDETERMINISTIC_COLUMNS]
    assert {k: again[0][k] for k in keep} == {k: one[k] for k in keep}


def test_perception_summary_counts_pairs_once() -> None:
    from tooluse.experiment.report import perception_summary

    def row(pair: str, method: str, dp: float | None, reason: str = "") -> dict[str, Any]:
        return {"perception": "camera", "pair_key": pair, "key": f"{pair}/{method}",
                "failure_reason": reason, "perception_position_error": dp,
                "perception_orientation_error": None if dp is None else math.radians(dp * 100)}

    rows = [row("a", "dmp", 0.001), row("a", "sequential-joint", 0.001),
            row("b", "dmp", 0.003), row("b", "sequential-joint", 0.003),
            row("c", "dmp", None, "perception"), row("c", "sequential-joint", None, "perception")]
    s = perception_summary(rows)["camera"]
    assert (s["runs"], s["perception_failures"], s["pairs_seen"]) == (6, 2, 2)
    assert s["position_mm"]["median"] == pytest.approx(2.0)
    assert s["position_mm"]["max"] == pytest.approx(3.0)
    assert s["orientation_deg"]["max"] == pytest.approx(0.3)
    assert perception_summary([{"key": "old", "failure_reason": ""}]) == {
        "unknown": {"runs": 1, "perception_failures": 0, "pairs_seen": 0}
    }


def test_cli_passes_perception(tmp_path: Path) -> None:
    import json

    import typer
    from typer.testing import CliRunner

    from tooluse.cli.experiment import register

    app = typer.Typer()

    @app.callback()
    def main() -> None:
        """Test app."""

    register(app)
    args = ["experiment", "--results", str(tmp_path), "--tools", "drill", "--configs", "c09",
            "--trial", "synthetic", "--workers", "1", "--no-progress"]
    result = CliRunner().invoke(app, [*args, "--perception", "camera"])
    assert result.exit_code == 0, result.output
    summary = json.loads((tmp_path / "paper" / "summary.json").read_text())
    assert set(summary["perception"]) == {"camera"}
    bad = CliRunner().invoke(app, [*args, "--perception", "x-ray"])
    assert bad.exit_code != 0


@pytest.mark.skipif(not HAVE_SIM, reason=f"the simulator pieces are not all built: {MISSING}")
def test_the_look_motion_clears_a_view_the_arm_hides() -> None:
    """Drill at c04: from neutral the arm hides the marker; after the simulated look motion
    the camera sees it, and the arms end the look back at neutral."""
    from tooluse.experiment.perception import look_and_perceive, perception_errors
    from tooluse.experiment.trial import _marker_options
    from tooluse.perception.aruco import MarkerNotFoundError
    from tooluse.sim.scene import build_scene

    spec = next(s for s in paper_protocol(["drill"], configs=["c04"], perception="camera"))
    scene = build_scene("drill", action_point=spec.action_point, options=_marker_options())
    with pytest.raises(MarkerNotFoundError):
        look_and_perceive(scene, rng=np.random.default_rng(0), look="none")
    seen = look_and_perceive(scene, rng=np.random.default_rng(0), seed=1, look="simulated")
    dp, dr = perception_errors(seen.pose, spec.action_point)
    assert dp < 0.003 and dr < math.radians(1.0)
    assert seen.info["look_neutral_error_m"] < 0.005
    assert seen.info["look_duration_s"] >= 3.5 - 1e-9
