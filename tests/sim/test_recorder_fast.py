"""The recorder's plain-Python fast path records exactly what the numpy code before the
speed work recorded: every signal and every collision, in an episode with contacts
between groups (the tool in its gripper, the tool driven into the workpiece)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")

import mujoco

from tooluse._schema import ARMS
from tooluse.frames import Pose
from tooluse.plan import PlanStep
from tooluse.sim import executor
from tooluse.sim.episode import Collision
from tooluse.sim.executor import ExecutorOptions, execute
from tooluse.sim.robot import opening_from_fingers
from tooluse.sim.scene import build_scene

from . import STANDIN, keyframe_plan, standin_add_tool


def _mat_to_xyzw(mat):  # type: ignore[no-untyped-def]
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, mat)
    return np.roll(quat, -1)


class _ReferenceRecorder(executor._Recorder):
    """``record`` and ``_contacts`` as they were before the speed work."""

    def record(self, t: float) -> None:
        sc, d, k = self.scene, self.scene.data, self.n
        names = sc.names
        self.times[k] = t
        for arm in ARMS:
            sid = names.grip_site[arm]
            self.ee_p[arm][k] = d.site_xpos[sid]
            self.ee_q[arm][k] = _mat_to_xyzw(d.site_xmat[sid])
            self.joints[arm][k] = d.qpos[names.arm_qpos[arm]]
            ql, qr = d.qpos[names.finger_qpos[arm]]
            self.opening[arm][k] = opening_from_fingers(float(ql), float(qr))
        if names.tool_body >= 0 and self._grip_from_tool is not None:
            self.button[k] = d.qpos[names.button_qpos]
            tip = names.tool_tip_site
            self.tip_p[k] = d.site_xpos[tip]
            self.tip_q[k] = _mat_to_xyzw(d.site_xmat[tip])
            grip = names.grip_site[sc.tool_arm]
            rot = d.site_xmat[grip].reshape(3, 3)
            want = d.site_xpos[grip] + rot @ self._grip_from_tool
            self.slip[k] = float(np.linalg.norm(d.xpos[names.tool_body] - want))
        else:
            self.tip_p[k] = self.ee_p[sc.tool_arm][k]
            self.tip_q[k] = self.ee_q[sc.tool_arm][k]
        self._contacts(t)
        self.n += 1

    def _contacts(self, t: float) -> None:
        d = self.scene.data
        pairs: dict[tuple[int, int], float] = {}
        if d.ncon:
            geoms = np.asarray(d.contact.geom)[: d.ncon]
            dist = np.asarray(d.contact.dist)[: d.ncon]
            active = np.asarray(d.contact.exclude)[: d.ncon] == 0
            bodies = self._geom_body[geoms]
            codes = self._group_code[bodies]
            keep = active & (codes[:, 0] >= 0) & (codes[:, 1] >= 0) & (
                codes[:, 0] != codes[:, 1]
            )
            for (b1, b2), dd in zip(bodies[keep].tolist(), dist[keep].tolist(), strict=True):
                key = (b1, b2) if b1 < b2 else (b2, b1)
                pairs[key] = max(pairs.get(key, 0.0), max(-dd, 0.0))
        for key, depth in sorted(pairs.items()):
            if key in self._active:
                i = self._active[key]
                c = self.collisions[i]
                if depth > c.depth:
                    self.collisions[i] = Collision(c.time, c.body_a, c.body_b, c.group_a,
                                                   c.group_b, depth)
            else:
                a, b = key
                self._active[key] = len(self.collisions)
                self.collisions.append(Collision(
                    float(t), self._body_names[a], self._body_names[b],
                    str(self._groups[a]), str(self._groups[b]), depth,
                ))
        for key in [k for k in self._active if k not in pairs]:
            del self._active[key]


def test_episode_with_contacts_is_recorded_bit_for_bit(monkeypatch) -> None:
    scene = build_scene("glue-pen", "right", tool_spec=STANDIN, tool_adder=standin_add_tool)
    n = {arm: scene.neutral_pose(arm) for arm in ARMS}
    p = scene.action_point.position
    down = Pose(np.array([p[0], p[1], p[2] + 0.05]), n["right"].quaternion)
    keys = {"right": [(0.0, n["right"], 0.0), (2.0, down, 0.0)]}
    plan = keyframe_plan(n, keys, (PlanStep("right", "motion", "mp0", 0.0, 2.0, 0.0),))
    got = execute(scene, plan, seed=1, options=ExecutorOptions.paper())
    monkeypatch.setattr(executor, "_Recorder", _ReferenceRecorder)
    want = execute(scene, plan, seed=1, options=ExecutorOptions.paper())
    assert len(got.collisions) >= 2  # the tool in its gripper, and the workpiece
    assert any("workpiece" in c.groups or "table" in c.groups for c in got.collisions)
    assert got.equals(want)
    assert [c.to_dict() for c in got.collisions] == [c.to_dict() for c in want.collisions]
