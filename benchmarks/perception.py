"""Benchmark: action-point detection with the head camera against the simulator's truth.

Over the experiment's workspace (a grid of x 0.55..0.85 m, y -0.45..0.05 m, yaw -30..30 deg
on the workpiece on the table, base frame) it builds the Baxter scene
(:func:`tooluse.sim.scene.build_scene`, no tool, arms at neutral) with an ArUco marker,
renders the head camera, detects the marker and compares the detected P with the true one
(the scene's ``action_point`` site). Reported per configuration: position and orientation
error (median, 95th percentile, max), detection rate, and time per detection including
rendering. Configurations vary the marker size, the image size, the edge refinement and
sensor noise, so the choice of the defaults can be checked.

Run: ``MUJOCO_GL=egl .venv/bin/python benchmarks/perception.py [--quick] [--output f.json]``
(``--scene test`` uses the stand-alone test scene instead of Baxter's).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import dataclass
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np

from tooluse._atomic import atomic_write_text
from tooluse.errors import PerceptionError
from tooluse.frames import Pose, yaw_pose


@dataclass(frozen=True)
class Config:
    name: str
    marker_size: float
    resolution: tuple[int, int]
    refine_edges: bool = True
    noise_std: float | None = None  # None: clean render
    tool: str | None = None  # held by the right arm
    look: bool = False  # arms swung out of the view for the picture (look_joint_positions)


def look_joints() -> dict[str, float]:
    """The look pose: neutral with each shoulder swung out (see look_joint_positions)."""
    from tooluse.perception.perceive import look_joint_positions

    return look_joint_positions()


CONFIGS = (
    Config("default 7 cm, 1280x960, noise 2", 0.07, (1280, 960), True, 2.0),
    Config("7 cm, 1280x960, clean", 0.07, (1280, 960), True, None),
    Config("7 cm, 1280x960, no edge refinement, noise 2", 0.07, (1280, 960), False, 2.0),
    Config("7 cm, 640x480, noise 2", 0.07, (640, 480), True, 2.0),
    Config("6 cm, 1280x960, noise 2", 0.06, (1280, 960), True, 2.0),
    Config("8 cm, 1280x960, noise 2", 0.08, (1280, 960), True, 2.0),
    Config("7 cm, 1280x960, noise 2, look pose", 0.07, (1280, 960), True, 2.0, None, True),
    Config("7 cm, 1280x960, noise 2, drill held", 0.07, (1280, 960), True, 2.0, "drill"),
    Config("7 cm, 1280x960, noise 2, drill held, look pose", 0.07, (1280, 960), True, 2.0,
           "drill", True),
)


#: Heights of P (m, base frame): workpieces 3, 8 and 13 cm thick on the table at -0.18 m
#: (-0.05 m is the experiment's seen P).
HEIGHTS = (-0.15, -0.10, -0.05)


def workspace_poses(quick: bool = False) -> list[Pose]:
    """The grid of action points: 4 x 4 positions x 3 yaws (48), or 2 x 2 x 2 with quick.

    The height cycles through :data:`HEIGHTS` along the grid.
    """
    n_xy, yaws = (2, (-30.0, 30.0)) if quick else (4, (-30.0, 0.0, 30.0))
    poses = []
    for x in np.linspace(0.55, 0.85, n_xy):
        for y in np.linspace(-0.45, 0.05, n_xy):
            for yaw in yaws:
                z = HEIGHTS[len(poses) % len(HEIGHTS)]
                poses.append(yaw_pose([x, y, z], np.radians(yaw)))
    return poses


def _build(scene_kind: str, pose: Pose, marker_size: float, tool: str | None = None) -> Any:
    from tooluse.perception.perceive import marker_scene_options

    if scene_kind == "baxter":
        from tooluse.sim.scene import build_scene

        return build_scene(tool, action_point=pose, options=marker_scene_options(
            marker_size=marker_size))
    from tooluse.perception.testscene import marker_test_scene

    return marker_test_scene(pose, marker_size=marker_size)


def _percentiles(values: list[float]) -> dict[str, float]:
    if not values:
        return {"median": float("nan"), "p95": float("nan"), "max": float("nan")}
    arr = np.asarray(values)
    return {
        "median": float(np.median(arr)),
        "p95": float(np.percentile(arr, 95)),
        "max": float(arr.max()),
    }


def run(scene_kind: str = "baxter", quick: bool = False, seed: int = 0,
        configs: tuple[Config, ...] = CONFIGS) -> list[dict[str, Any]]:
    from tooluse.perception.camera import CameraRenderer
    from tooluse.perception.perceive import (
        MarkerOccludedError,
        perceive_action_point,
        true_action_point,
    )

    poses = workspace_poses(quick)
    if scene_kind != "baxter":
        configs = tuple(c for c in configs if c.tool is None and not c.look)
    rows: dict[str, dict[str, Any]] = {
        c.name: {"pos": [], "rot": [], "time": [], "reproj": [], "failures": []} for c in configs
    }
    keys = sorted({(c.marker_size, c.tool or "") for c in configs})
    for size, tool in keys:
        group = [c for c in configs if (c.marker_size, c.tool or "") == (size, tool)]
        for k, pose in enumerate(poses):
            scene = _build(scene_kind, pose, size, tool or None)
            truth = true_action_point(scene)
            for config in group:
                rng = np.random.default_rng([seed, k]) if config.noise_std is not None else None
                width, height = config.resolution
                t0 = time.perf_counter()
                try:
                    with CameraRenderer(scene.model, "head_camera", width, height) as renderer:
                        t0 = time.perf_counter()  # exclude GL context creation: once per run
                        found, _ = perceive_action_point(
                            scene, 0, rng, marker_size=size, renderer=renderer,
                            noise_std=config.noise_std or 0.0,
                            refine_edges=config.refine_edges,
                            joint_positions=look_joints() if config.look else None,
                        )
                        elapsed = time.perf_counter() - t0
                except PerceptionError as exc:
                    rows[config.name]["failures"].append({
                        "pose": pose.to_dict(), "error": str(exc),
                        "occluded": isinstance(exc, MarkerOccludedError),
                    })
                    continue
                dp, da = found.distance_to(truth)
                row = rows[config.name]
                row["pos"].append(dp * 1000.0)
                row["rot"].append(float(np.degrees(da)))
                row["time"].append(elapsed * 1000.0)
    results = []
    for config in configs:
        row = rows[config.name]
        n_ok = len(row["pos"])
        occluded = sum(1 for f in row["failures"] if f["occluded"])
        visible = len(poses) - occluded
        results.append({
            "config": config.name,
            "marker_size_m": config.marker_size,
            "resolution": list(config.resolution),
            "refine_edges": config.refine_edges,
            "noise_std": config.noise_std or 0.0,
            "poses": len(poses),
            "detection_rate": n_ok / len(poses),
            "occluded": occluded,
            "detection_rate_visible": n_ok / visible if visible else float("nan"),
            "position_error_mm": _percentiles(row["pos"]),
            "orientation_error_deg": _percentiles(row["rot"]),
            "time_per_detection_ms": _percentiles(row["time"]),
            "failures": row["failures"],
        })
    return results


def format_table(results: list[dict[str, Any]]) -> str:
    head = (f"{'configuration':46s} {'det':>5s} {'vis':>5s}  {'pos mm med/p95/max':>20s}  "
            f"{'rot deg med/p95/max':>20s}  {'ms med':>7s}")
    lines = [head, "-" * len(head)]
    lines.insert(0, "det: detected / all poses; vis: detected / poses not hidden by the arm")
    for r in results:
        p, o, t = r["position_error_mm"], r["orientation_error_deg"], r["time_per_detection_ms"]
        lines.append(
            f"{r['config']:46s} {100 * r['detection_rate']:4.0f}% "
            f"{100 * r['detection_rate_visible']:4.0f}%  "
            f"{p['median']:6.2f}/{p['p95']:6.2f}/{p['max']:6.2f}  "
            f"{o['median']:6.3f}/{o['p95']:6.3f}/{o['max']:6.3f}  {t['median']:7.0f}"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", choices=("baxter", "test"), default="baxter")
    parser.add_argument("--quick", action="store_true", help="8 poses, default config only")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--output", help="write the results as JSON here")
    parser.add_argument("--only", default="", help="run the configurations whose name has this")
    args = parser.parse_args(argv)
    configs = CONFIGS[:1] if args.quick else CONFIGS
    if args.only:
        configs = tuple(c for c in CONFIGS if args.only in c.name)
    t0 = time.perf_counter()
    results = run(args.scene, args.quick, args.seed, configs)
    print(f"scene: {args.scene}, {results[0]['poses']} poses, "
          f"{time.perf_counter() - t0:.0f} s in total")
    print(format_table(results))
    for r in results:
        for failure in r["failures"][:3]:
            print(f"  [{r['config']}] {failure['error']}")
    if args.output:
        atomic_write_text(args.output, json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
