"""Files for the viewer's tests: a synthetic demonstration with its model and a plan for a
new P', and a short simulated set (teacher demonstration, plan, executed episode)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tooluse.frames import Pose


@pytest.fixture(scope="session")
def synthetic_files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    from tooluse.model import ToolUseModel
    from tooluse.synthetic import synthetic_demo

    out = tmp_path_factory.mktemp("synthetic")
    demo = synthetic_demo("glue-pen", rate=50.0).demo
    model = ToolUseModel.learn(demo)
    p = demo.action_point()
    new_p = Pose(p.position + np.array([0.05, 0.08, 0.0]), p.quaternion)
    starts = {a: demo.arms[a].pose(0) for a in ("left", "right")}
    plan = model.plan(new_p, starts)
    baseline = model.plan(new_p, starts, method="sequential-joint")
    files = {"demo": out / "demo.parquet", "model": out / "model.json",
             "plan": out / "new.plan.parquet", "baseline": out / "baseline.plan.parquet"}
    demo.to_parquet(files["demo"])
    model.save(files["model"])
    plan.to_parquet(files["plan"])
    baseline.to_parquet(files["baseline"])
    return files


@pytest.fixture(scope="session")
def sim_files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The simulated teacher (fast), a model, its plan for a shifted P' and the episode."""
    pytest.importorskip("mujoco")
    from tooluse.model import ToolUseModel
    from tooluse.sim import teacher
    from tooluse.sim.executor import execute
    from tooluse.sim.scene import build_scene

    out = tmp_path_factory.mktemp("sim")
    p = teacher.seen_action_point("glue-pen", "right")
    demo = teacher.teach("glue-pen", p, tool_arm="right", seed=0, speed=2.0)
    model = ToolUseModel.learn(demo)
    new_p = Pose(p.position + np.array([0.03, 0.03, 0.0]), p.quaternion)
    scene = build_scene("glue-pen", "right", new_p)
    plan = model.plan(new_p, {a: scene.neutral_pose(a) for a in ("left", "right")})
    episode = execute(scene, plan, seed=0)
    files = {"demo": out / "glue-pen.parquet", "plan": out / "run.plan.parquet",
             "episode": out / "run.episode.parquet"}
    demo.to_parquet(files["demo"])
    plan.to_parquet(files["plan"])
    episode.to_parquet(files["episode"])
    return files
