"""DMP quickstart: learn a motion from one noisy recording, then move it somewhere new.

    .venv/bin/python examples/dmp_quickstart.py [out/dmp_quickstart.png]

A 2 s reach recorded at 100 Hz with 0.2 mm sensor noise is learned by a PositionDMP,
reproduced, then generalised to a goal 12 cm away and played 50 % slower. The script
prints the reproduction RMS and writes a plot.
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from tooluse.dmp import PositionDMP


def recorded_reach(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times, noisy positions and the true positions of a curved 3-D reach (100 Hz)."""
    t = np.arange(0.0, 2.0 + 1e-9, 0.01)
    xi = t / t[-1]
    s = 10 * xi**3 - 15 * xi**4 + 6 * xi**5  # minimum-jerk progress
    start, goal = np.array([0.55, 0.30, 0.20]), np.array([0.70, -0.10, 0.12])
    truth = start + np.outer(s, goal - start)
    truth[:, 2] += 0.12 * np.sin(np.pi * xi) ** 2  # lift over an obstacle
    truth[:, 0] += 0.04 * np.sin(2 * np.pi * xi) * np.sin(np.pi * xi)
    noisy = truth + rng.normal(scale=2e-4, size=truth.shape)
    return t, noisy, truth


def main(argv: list[str]) -> int:
    out = Path(argv[0] if argv else "out/dmp_quickstart.png")
    rng = np.random.default_rng(0)
    t, recorded, truth = recorded_reach(rng)

    dmp = PositionDMP(n_basis=50).fit(t, recorded)
    replay = dmp.rollout()
    rms_truth = float(np.sqrt(np.mean((replay.positions - truth) ** 2)))
    rms_data = float(np.sqrt(np.mean((replay.positions - recorded) ** 2)))
    print(
        f"reproduction RMS: {rms_truth * 1e3:.3f} mm vs the true path, "
        f"{rms_data * 1e3:.3f} mm vs the noisy samples"
    )

    new_goal = dmp.goal_ + np.array([0.0, 0.12, 0.0])
    moved = dmp.rollout(goal=new_goal, duration=1.5 * dmp.duration_, dt=0.01)
    end_error = float(np.linalg.norm(moved.positions[-1] - new_goal))
    print(f"new goal reached to {end_error * 1e3:.4f} mm after {moved.times[-1]:.2f} s")

    fig = plt.figure(figsize=(11, 4.5))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    ax.plot(*recorded.T, ".", ms=2, color="0.6", label="recording (100 Hz, noisy)")
    ax.plot(*replay.positions.T, color="C0", label="DMP reproduction")
    ax.plot(*moved.positions.T, color="C1", label="new goal, 1.5x slower")
    ax.scatter(*new_goal, color="C1", marker="x", s=60)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(loc="upper left", fontsize=8)
    ax2 = fig.add_subplot(1, 2, 2)
    ax2.plot(
        replay.times, np.linalg.norm(replay.velocities, axis=1), color="C0", label="reproduction"
    )
    ax2.plot(
        moved.times, np.linalg.norm(moved.velocities, axis=1), color="C1", label="new goal, slower"
    )
    ax2.set_xlabel("time [s]")
    ax2.set_ylabel("speed [m/s]")
    ax2.legend(fontsize=8)
    fig.suptitle(f"PositionDMP: reproduction RMS {rms_truth * 1e3:.3f} mm")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
