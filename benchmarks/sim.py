"""Simulation speed: physics, per-tick IK and full episodes on the dual-arm Baxter scene.

Targets (single-threaded): physics + control + IK at >= 5x real time, and one ~20 s
episode in <= 4 s wall. The peer for IK is the straightforward use of mink on the whole
scene model (both arms, fingers, tool free joint and button in one QP) against our
per-arm 7-variable problems.

    .venv/bin/python benchmarks/sim.py
"""

from __future__ import annotations

import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
sys.path.insert(0, str(Path(__file__).resolve().parent))

import mink
import mujoco
import numpy as np

from _common import fmt_time, print_table, time_call
from tooluse.frames import Pose
from tooluse.sim.collision import build_collision_model
from tooluse.sim.executor import ExecutorOptions, execute
from tooluse.sim.ik import ArmIK
from tooluse.sim.robot import GRIP_SITE
from tooluse.sim.scene import build_scene


def _teacher_plan(scene, tool: str):  # type: ignore[no-untyped-def]
    from tooluse.sim import teacher

    neutral = {arm: scene.neutral_pose(arm) for arm in ("left", "right")}
    return teacher.teaching_script(tool, scene.action_point, neutral, tool_arm=scene.tool_arm,
                                   seed=0).plan


def _physics_rate(scene, seconds: float = 2.0) -> float:
    scene.reset()
    n = round(seconds / scene.model.opt.timestep)
    t0 = time.process_time()
    for _ in range(n):
        mujoco.mj_step(scene.model, scene.data)
    return n / (time.process_time() - t0)


def _full_model_track(scene, target: Pose):  # type: ignore[no-untyped-def]
    """The peer: mink on the whole scene model, both arms' frame tasks in one QP."""
    model = scene.model
    config = mink.Configuration(model)
    config.update(scene.data.qpos.copy())
    tasks = []
    for arm in ("left", "right"):
        task = mink.FrameTask(GRIP_SITE[arm], "site", position_cost=1.0, orientation_cost=0.5)
        task.set_target(config.get_transform_frame_to_world(GRIP_SITE[arm], "site"))
        tasks.append(task)
    q = target.quaternion
    tasks[1].set_target(mink.SE3(np.array([q[3], q[0], q[1], q[2], *target.position])))
    posture = mink.PostureTask(model, cost=1e-2)
    posture.set_target(config.q.copy())
    limits = [mink.ConfigurationLimit(model)]

    def tick() -> None:
        v = mink.solve_ik(config, [*tasks, posture], 0.01, solver="daqp", damping=1e-6,
                          limits=limits)
        config.integrate_inplace(v, 0.01)

    return tick


def main() -> None:
    tool = "drill"
    scene = build_scene(tool, "right")
    plan = _teacher_plan(scene, tool)

    # 1. components
    phys = _physics_rate(scene)
    ik = {arm: ArmIK(arm) for arm in ("left", "right")}
    q = scene.neutral_q["right"].copy()
    target = Pose(scene.neutral_pose("right").position + np.array([0.02, 0.03, 0.02]),
                  scene.neutral_pose("right").quaternion)
    ours_med, ours_best = time_call(lambda: ik["right"].track(target, q, 0.01, 1))
    scene.reset()
    peer_med, peer_best = time_call(_full_model_track(scene, target))
    print_table(
        "components (single-threaded)",
        ["what", "median", "best", "note"],
        [
            ["physics step (dual arm + drill)", fmt_time(1 / phys), fmt_time(1 / phys),
             f"{phys:,.0f} steps/s = {phys * scene.model.opt.timestep:.1f}x real time"],
            ["IK tick, one arm (ours: 7-var QP)", fmt_time(ours_med), fmt_time(ours_best), ""],
            ["IK tick, whole model (peer)", fmt_time(peer_med), fmt_time(peer_best),
             f"ours is {peer_best / ours_best:.1f}x faster per iteration"],
        ],
    )

    phys_rt = phys * scene.model.opt.timestep  # simulated seconds per CPU second, physics

    # 2. full episodes (physics + control + IK + recording), both executions
    cm = build_collision_model(scene)
    aware_ik = ArmIK("right", collision=cm)
    aware_ik.set_world({"left": scene.neutral_q["left"]}, {"left": 1.0, "right": 0.0})
    aware_med, aware_best = time_call(
        lambda: aware_ik.track_arrays(target.position, target.quaternion, q, 0.01, 1))
    print(f"IK tick, one arm, collision-aware: {fmt_time(aware_med)} median "
          f"({aware_best / ours_best:.1f}x the plain tick)")
    # the default execution checks (sweeps) the whole plan before moving, replanning and
    # time scaling where it must: the episode a user runs; without the check, the IK runs
    # inside the control loop (what the figures before 23 Dec 2026 measured)
    for name, label, options in (
        ("aware", "aware execution, default (pre-motion check)",
         ExecutorOptions.for_execution("aware")),
        ("aware", "aware execution, no pre-motion check",
         ExecutorOptions.for_execution("aware", check_plan=False)),
        ("paper", "paper execution, no pre-motion check",
         ExecutorOptions.for_execution("paper", check_plan=False)),
    ):
        walls, cpus = [], []
        episode = None
        for _ in range(3):
            w0, c0 = time.perf_counter(), time.process_time()
            episode = execute(scene, plan, seed=0, options=options)
            cpus.append(time.process_time() - c0)
            walls.append(time.perf_counter() - w0)
        assert episode is not None
        sim_time = episode.duration
        best_cpu, med_wall = min(cpus), statistics.median(walls)
        target_rt = ">= 20x" if name == "aware" else ">= 5x"
        bound = sim_time / phys_rt
        print_table(
            f"full {tool} episode from the teacher's plan, {label} ({sim_time:.1f} s "
            f"simulated, {len(episode)} ticks)",
            ["measure", "value", "target"],
            [
                ["wall time (median of 3)", fmt_time(med_wall), "<= 4 s"],
                ["CPU time (best of 3)", fmt_time(best_cpu), ""],
                ["real-time factor (CPU)", f"{sim_time / best_cpu:.1f}x", target_rt],
                ["real-time factor (wall, median)", f"{sim_time / med_wall:.1f}x", ""],
                ["CPU / physics-only bound", f"{best_cpu / bound:.1f}x", ""],
                ["timed out", str(episode.timed_out), ""],
            ],
        )
        print(f"episode ({label}): {sim_time:.1f} s simulated in {med_wall:.2f} s wall "
              f"({sim_time / med_wall:.1f}x real time), CPU {best_cpu:.2f} s "
              f"({sim_time / best_cpu:.1f}x; {best_cpu / bound:.1f}x its physics-only bound "
              f"of {fmt_time(bound)})")

    # 3. video views (what a kept run's video costs per frame and camera)
    _views(scene)


def _views(scene, width: int = 480, height: int = 360, n: int = 20) -> None:  # type: ignore[no-untyped-def]
    """One 480 x 360 view (head and side cameras in turn), antialiased (the model's
    offscreen multisampling, ``tooluse sim run --video``) and not (the experiment's videos)."""
    from tooluse.sim.render import CAMERAS, _renderer

    rows = []
    for antialias in (True, False):
        renderer = _renderer(scene, width, height, antialias)
        try:
            renderer.update_scene(scene.data, CAMERAS[0])
            renderer.render()  # the first frame sets up the buffers
            cpus, walls = [], []
            for i in range(n):
                w0, c0 = time.perf_counter(), time.process_time()
                renderer.update_scene(scene.data, CAMERAS[i % len(CAMERAS)])
                renderer.render()
                cpus.append(time.process_time() - c0)
                walls.append(time.perf_counter() - w0)
        finally:
            renderer.close()
        rows.append([f"{width} x {height} view, antialias {'on' if antialias else 'off'}",
                     fmt_time(statistics.median(walls)), fmt_time(min(cpus)),
                     f"offsamples {scene.model.vis.quality.offsamples if antialias else 0}"])
    print_table("video views (render_episode: two per frame, 10 frames per simulated s)",
                ["what", "wall (median)", "CPU (best; with the GL threads)", "note"], rows)


if __name__ == "__main__":
    main()
