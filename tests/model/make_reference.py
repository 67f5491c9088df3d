"""Write the fixtures of tests/model/test_model_files_and_base_rule.py from the code as it is.

Run with the pre-follow-tool code (commit efac2c8) to freeze its plans:
``PYTHONPATH=<efac2c8 checkout>/src python tests/model/make_reference.py --freeze NOTE``
adds this machine's set to ``base_reference.json`` (a SHA-256 digest of every plan array, bit
for bit, and a few summaries for diagnosing a mismatch, per machine arithmetic:
tests/frozen_arithmetic.py); ``--check`` compares with this machine's set; ``--files`` writes
``model_v1_drill.json`` (a schema-version-1 model file) and ``plan_v1_drill.parquet`` (a plan
file without joint columns), as that code wrote them on 17 Dec 2026. Re-running it with newer
code must not be needed: the test asserts that ``return_rule="base"`` still gives these very
numbers.
"""

from __future__ import annotations

import hashlib
import inspect
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from frozen_arithmetic import add_set, frozen_here
from tooluse.frames import Pose
from tooluse.model import ToolUseModel
from tooluse.synthetic import synthetic_demo

HERE = Path(__file__).parent / "data"
FIELDS = ("positions", "quaternions", "linear_velocities", "angular_velocities",
          "gripper_command")


def scenarios() -> list[dict[str, Any]]:
    """(name, demo options, plan options); poses as (xyz, rpy)."""
    return [
        {"name": "drill-seen", "demo": {"tool": "drill"}, "plan": {}},
        {"name": "drill-moved", "demo": {"tool": "drill"},
         "plan": {"action_point": ((0.80, 0.07, -0.03), (0.0, 0.0, 0.45)),
                  "start_offset": (0.02, -0.03, 0.04), "duration_scale": 1.3}},
        {"name": "glue-pen-2-presses", "demo": {"tool": "glue-pen", "press_cycles": 2},
         "plan": {"action_point": ((0.70, -0.10, -0.06), (0.0, 0.0, -0.35))}},
        {"name": "tacker-left-tool-return",
         "demo": {"tool": "tacker", "tool_arm": "left", "tool_return": True},
         "plan": {"action_point": ((0.75, 0.12, -0.05), (0.05, -0.02, 0.6)), "dt": 0.02}},
        {"name": "drill-cartesian", "demo": {"tool": "drill"},
         "plan": {"action_point": ((0.80, 0.07, -0.03), (0.0, 0.0, 0.45)),
                  "method": "sequential-cartesian"}},
        {"name": "drill-joint", "demo": {"tool": "drill"},
         "plan": {"action_point": ((0.80, 0.07, -0.03), (0.0, 0.0, 0.45)),
                  "method": "sequential-joint"}},
    ]


def make_plan(model: ToolUseModel, demo_ap: Pose, opts: dict[str, Any], **extra: Any) -> Any:
    o = dict(opts)
    ap = demo_ap
    if "action_point" in o:
        xyz, rpy = o.pop("action_point")
        ap = Pose.from_xyz_rpy(xyz, rpy)
    starts = None
    if "start_offset" in o:
        off = np.asarray(o.pop("start_offset"))
        starts = {a: Pose(p.position + off, p.quaternion) for a, p in model.start_poses.items()}
    return model.plan(ap, starts, **o, **extra)


def digest(a: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(a, dtype=np.float64).tobytes()).hexdigest()


def describe(plan: Any) -> dict[str, Any]:
    out: dict[str, Any] = {"times": digest(plan.times), "n": len(plan.times),
                           "steps": [s.to_dict() for s in plan.steps], "arms": {}}
    for arm, a in plan.arms.items():
        out["arms"][arm] = {
            f: {"sha256": digest(getattr(a, f)), "sum": float(np.sum(getattr(a, f))),
                "last": np.atleast_1d(getattr(a, f)[-1]).tolist()}
            for f in FIELDS
        }
    return out


def main() -> None:
    extra: dict[str, Any] = {}
    if "return_rule" in inspect.signature(ToolUseModel.plan).parameters:
        extra["return_rule"] = "base"
    ref = {}
    for sc in scenarios():
        demo = synthetic_demo(**sc["demo"]).demo
        method = sc["plan"].get("method", "dmp")
        model = ToolUseModel.learn(demo)
        plan = make_plan(model, demo.action_point(), sc["plan"], **extra)
        ref[sc["name"]] = describe(plan)
        if method != "dmp":  # a baseline model gives the same plan
            ref[sc["name"] + "-model"] = describe(make_plan(
                ToolUseModel.learn(demo, method=method), demo.action_point(),
                {k: v for k, v in sc["plan"].items() if k != "method"}, **extra))
    sets_file = HERE / "base_reference.json"
    if len(sys.argv) > 1 and sys.argv[1] == "--check":
        here = frozen_here(json.loads(sets_file.read_text())["sets"])
        print("no set of this machine" if here is None else
              "identical" if here["ref"] == ref else "DIFFERENT")
    elif len(sys.argv) > 2 and sys.argv[1] == "--freeze":
        add_set(sets_file, "ref", ref, sys.argv[2])
        print(f"stored this machine's set in {sets_file}")
    elif len(sys.argv) > 1 and sys.argv[1] == "--files":
        demo = synthetic_demo("drill").demo
        model = ToolUseModel.learn(demo)
        model.save(HERE / "model_v1_drill.json")
        model.plan(demo.action_point(), dt=0.1).to_parquet(HERE / "plan_v1_drill.parquet")
    else:
        print(__doc__)


if __name__ == "__main__":
    main()
