"""Synthetic draws for the frame-recovery tests and measurement (no test functions here).

One draw: D demonstrations, each with its own frames --

* ``action``: P_d, uniform in a 0.2 x 0.2 x 0.06 m box, yaw uniform in +-30 deg;
* ``tool``: the other arm's hand, ``P_d @ delta_d`` with ``delta_d`` a grasp/placement
  offset of up to +-3 cm per axis and +-10 deg about each axis, different per demonstration;
* ``base``: the identity;
* ``start``: the arm's start pose, a neutral pose moved by up to +-3 cm / +-10 deg --

and, per true frame, one segment whose goal is fixed in that frame (a random local goal)
and observed with Gaussian noise: ``noise_m`` RMS in position (per axis ``noise_m / sqrt 3``)
and ``noise_rad`` RMS in angle (a random rotation vector, per axis ``noise_rad / sqrt 3``).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from tooluse.frames import Pose

TRUE_FRAMES = ("action", "tool", "base", "start")
NEUTRAL = Pose.from_xyz_rpy((0.58, 0.18, 0.10), (math.pi, 0.0, 0.0))


def _pose(rng: np.random.Generator, centre: Pose, dx: float, dang: float) -> Pose:
    off = Pose(rng.uniform(-dx, dx, 3), Rotation.from_rotvec(rng.uniform(-dang, dang, 3))
               .as_quat())
    return centre @ off


def _noisy(rng: np.random.Generator, pose: Pose, noise_m: float, noise_rad: float) -> Pose:
    dp = rng.normal(0.0, noise_m / math.sqrt(3.0), 3)
    dq = Rotation.from_rotvec(rng.normal(0.0, noise_rad / math.sqrt(3.0), 3)).as_quat()
    return Pose(pose.position + dp, (Rotation.from_quat(dq) * Rotation.from_quat(
        pose.quaternion)).as_quat())


def draw(
    rng: np.random.Generator, n_demos: int = 3, noise_m: float = 0.002,
    noise_rad: float = math.radians(1.0),
) -> dict[str, dict[str, tuple[np.ndarray, np.ndarray]]]:
    """Per true frame, the candidates' goals ``{frame: (positions, quaternions)}``."""
    frames: dict[str, list[Pose]] = {f: [] for f in TRUE_FRAMES}
    for _ in range(n_demos):
        p = Pose.from_xyz_rpy((rng.uniform(0.62, 0.82), rng.uniform(-0.1, 0.1),
                               rng.uniform(-0.09, -0.03)),
                              (0.0, 0.0, rng.uniform(-math.radians(30), math.radians(30))))
        frames["action"].append(p)
        frames["tool"].append(_pose(rng, p, 0.03, math.radians(10)))
        frames["base"].append(Pose.identity())
        frames["start"].append(_pose(rng, NEUTRAL, 0.03, math.radians(10)))
    out = {}
    for true in TRUE_FRAMES:
        local = Pose(rng.uniform(-0.15, 0.15, 3),
                     Rotation.from_rotvec(rng.uniform(-1.0, 1.0, 3)).as_quat())
        if true in ("base", "start"):
            local = Pose(local.position + np.array([0.6, 0.0, 0.1]) * (true == "base"),
                         local.quaternion)
        goals = [_noisy(rng, f @ local, noise_m, noise_rad) for f in frames[true]]
        cands = {}
        for name, poses in frames.items():
            rel = [f.inverse() @ g for f, g in zip(poses, goals, strict=True)]
            cands[name] = (np.array([r.position for r in rel]),
                           np.array([r.quaternion for r in rel]))
        out[true] = cands
    return out


def wrong_rule(true: str) -> str:
    """A rule frame that is *not* the true one (so a fallback counts as a miss)."""
    return "base" if true == "action" else "action"


def recovery_rate(n_draws: int, n_demos: int = 3, seed: int = 12) -> dict[str, float]:
    """Fraction of draws in which each true frame is chosen (the rule always wrong)."""
    from tooluse.model.frame_choice import choose

    rng = np.random.default_rng(seed)
    hits = dict.fromkeys(TRUE_FRAMES, 0)
    for _ in range(n_draws):
        goals = draw(rng, n_demos)
        for true in TRUE_FRAMES:
            hits[true] += choose(goals[true], wrong_rule(true)).frame == true
    return {k: v / n_draws for k, v in hits.items()}


if __name__ == "__main__":  # the measurement in docs/model.md: python tests/model/frame_draws.py
    import sys

    n = int(sys.argv[1]) if len(sys.argv) > 1 else 2000
    for demos in (3, 5):
        print(f"{demos} demonstrations, {n} draws:", recovery_rate(n, demos))
