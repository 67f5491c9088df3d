"""return_rule="base" is the code before the rule, bit for bit; model files 1 and 2."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from frozen_arithmetic import check_frozen
from tooluse.errors import FileFormatError, ModelError, SchemaVersionError
from tooluse.frames import Pose
from tooluse.model import MODEL_SCHEMA_VERSION, ToolUseModel
from tooluse.plan import Plan
from tooluse.synthetic import synthetic_demo

DATA = Path(__file__).parent / "data"
FIELDS = ("positions", "quaternions", "linear_velocities", "angular_velocities",
          "gripper_command")
#: what a plan computed here may differ from one in a file written on another machine (m,
#: rad, m/s, rad/s): the machines' round-off in the fit and the rollout, seen up to 2.1e-9
#: (numpy's vector kernels and OpenBLAS's differ by CPU); bit-identity on one machine is
#: what test_base_rule_reproduces_the_plans_before_the_rule_bit_for_bit checks
CROSS_MACHINE = 1e-7


def _reference_module():
    spec = importlib.util.spec_from_file_location("make_reference",
                                                  Path(__file__).parent / "make_reference.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_base_rule_reproduces_the_plans_before_the_rule_bit_for_bit() -> None:
    """Digests of every plan array frozen from the code before the return rule (and the
    package split): drill at the seen and a moved P' with moved start poses and
    duration_scale, two presses, a left tool arm with its own return, both baselines. Bit
    for bit per machine arithmetic: the digests are stored per machine probe
    (tests/frozen_arithmetic.py), each set computed by the code before the rule (efac2c8)."""
    mod = _reference_module()
    got = {}
    for sc in mod.scenarios():
        demo = synthetic_demo(**sc["demo"]).demo
        plan = mod.make_plan(ToolUseModel.learn(demo), demo.action_point(), sc["plan"],
                             return_rule="base")
        assert plan.metadata["return_rule"] == "base"
        got[sc["name"]] = mod.describe(plan)
    sets = [{**s, "ref": {name: s["ref"][name] for name in got}}
            for s in json.loads((DATA / "base_reference.json").read_text())["sets"]]
    check_frozen(got, sets, "ref", "the base rule's plans", compare=_compare_plans)


def _compare_plans(got: dict, want: dict) -> None:
    """Raise at the first plan array that differs, with its sums and last samples."""
    for name, g_plan in got.items():
        w_plan = want[name]
        assert g_plan["steps"] == w_plan["steps"], name
        assert g_plan["times"] == w_plan["times"], name
        for arm in ("left", "right"):
            for f in FIELDS:
                g, w = g_plan["arms"][arm][f], w_plan["arms"][arm][f]
                assert g["sha256"] == w["sha256"], (
                    f"{name} {arm} {f}: sum {g['sum']!r} vs {w['sum']!r}, "
                    f"last {g['last']} vs {w['last']}"
                )


def test_a_schema_1_model_loads_and_replays_the_base_rule(tmp_path) -> None:
    old = ToolUseModel.load(DATA / "model_v1_drill.json")
    assert json.loads((DATA / "model_v1_drill.json").read_text())["schema_version"] == 1
    assert old.release_clearance is None and not old.can_follow_tool
    assert old.default_return_rule == "base" and not old.has_joint_reference
    assert all(s.follow is None and s.joints is None for s in old.segments)
    demo = synthetic_demo("drill").demo
    fresh = ToolUseModel.learn(demo)
    p2 = Pose.from_xyz_rpy((0.78, 0.06, -0.05), (0.0, 0.0, 0.4))
    a, b = old.plan(p2), fresh.plan(p2, return_rule="base")
    assert a.metadata["return_rule"] == "base"
    for arm in ("left", "right"):
        assert a.arms[arm].joint_reference is None
        for f in FIELDS:  # the file's weights were fitted on another machine: its round-off
            np.testing.assert_allclose(getattr(a.arms[arm], f), getattr(b.arms[arm], f),
                                       rtol=0, atol=CROSS_MACHINE)
    with pytest.raises(ModelError, match="re-learn"):
        old.plan(p2, return_rule="follow-tool")
    old.plan(p2, method="sequential-joint", return_rule="follow-tool")  # baselines: no rule
    # saved again it is a current (schema-3) file without the rule's data, and stays so
    path = old.save(tmp_path / "upgraded.json")
    data = json.loads(path.read_text())
    assert data["schema_version"] == MODEL_SCHEMA_VERSION == 3
    assert data["release_clearance"] is None
    again = ToolUseModel.load(path)
    assert again.to_dict() == old.to_dict() and again.default_return_rule == "base"


def test_schema_2_round_trip_is_identical(tmp_path) -> None:
    demo = synthetic_demo("tacker", tool_return=True).demo
    names = [f"{a}_{j}" for a in ("right", "left") for j in ("s0", "s1", "e0", "e1", "w0", "w1",
                                                              "w2")]
    joints = np.sin(np.outer(demo.times, np.arange(1, 15) * 0.1) + np.arange(14))
    demo = type(demo)(demo.times, demo.arms, demo.action_point_positions,
                      demo.action_point_quaternions, demo.tool, demo.tool_arm,
                      joint_names=tuple(names), joint_positions=joints)
    model = ToolUseModel.learn(demo, release_clearance=0.05)
    path = model.save(tmp_path / "m.json")
    loaded = ToolUseModel.load(path)
    assert loaded.to_dict() == model.to_dict()
    assert loaded.release_clearance == 0.05 and loaded.has_joint_reference
    for s, t in zip(model.segments, loaded.segments, strict=True):
        assert (s.follow is None) == (t.follow is None)
        if s.follow is not None and t.follow is not None:
            np.testing.assert_array_equal(s.follow.distance, t.follow.distance)
            assert s.follow.dmp.to_dict() == t.follow.dmp.to_dict()
        if s.joints is not None:
            np.testing.assert_array_equal(s.joints, t.joints)
    p2 = Pose.from_xyz_rpy((0.7, 0.1, -0.05), (0.0, 0.0, -0.4))
    model.plan(p2)  # warm caches on one side: plans still agree bit for bit
    a, b = model.plan(p2), loaded.plan(p2)
    assert a.metadata == b.metadata and a.metadata["return_rule"] == "follow-tool"
    for arm in ("left", "right"):
        for f in (*FIELDS, "joint_reference"):
            np.testing.assert_array_equal(getattr(a.arms[arm], f), getattr(b.arms[arm], f))
    data = json.loads(path.read_text())
    seg = next(s for s in data["segments"] if s["follow"] is not None)
    assert set(seg["follow"]) == {"start", "goal", "distance", "dmp"}
    assert len(seg["joints"]) == len(seg["follow"]["distance"]) and len(seg["joints"][0]) == 7


def test_bad_schema_2_files(tmp_path) -> None:
    model = ToolUseModel.learn(synthetic_demo("drill").demo)
    data = model.to_dict()
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({**data, "schema_version": 4}))
    with pytest.raises(SchemaVersionError, match=r"schema_version 4.*1 or 2 or 3"):
        ToolUseModel.load(bad)
    bad.write_text(json.dumps({**data, "schema_version": 1}))  # v1 cannot carry v2 fields
    with pytest.raises(FileFormatError, match="schema-2 segment fields"):
        ToolUseModel.load(bad)
    bad.write_text(json.dumps({**data, "release_clearance": -0.02}))
    with pytest.raises(FileFormatError, match="release_clearance"):
        ToolUseModel.load(bad)
    broken = json.loads(json.dumps(data))
    seg = next(s for s in broken["segments"] if s["follow"] is not None)
    seg["follow"]["distance"] = seg["follow"]["distance"][::-1]
    bad.write_text(json.dumps(broken))
    with pytest.raises(ModelError, match="non-decreasing"):
        ToolUseModel.load(bad)


def test_old_plan_files_load_without_a_joint_reference() -> None:
    old = Plan.from_parquet(DATA / "plan_v1_drill.parquet")
    demo = synthetic_demo("drill").demo
    new = ToolUseModel.learn(demo).plan(demo.action_point(), dt=0.1, return_rule="base")
    assert not old.has_joint_reference and "return_rule" not in old.metadata
    np.testing.assert_array_equal(old.times, new.times)
    for arm in ("left", "right"):
        assert old.arms[arm].joint_reference is None
        for f in FIELDS:  # the file was planned on another machine: its round-off
            np.testing.assert_allclose(getattr(old.arms[arm], f), getattr(new.arms[arm], f),
                                       rtol=0, atol=CROSS_MACHINE)


def test_every_name_importable_before_the_split_still_is() -> None:
    import tooluse.model as m

    for name in ("ToolUseModel", "LearnedSegment", "learn", "load_model", "DEFAULT_DT",
                 "FRAMES", "METHODS", "MODEL_SCHEMA_VERSION", "check_method", "AUTO_N_BASIS",
                 "DEFAULT_FIT_TOLERANCE", "reproduction_error", "_fit_pose_dmp", "_compose",
                 "_compose_rows", "_distance", "_resample", "_grid", "_qmul",
                 "_rotation_matrix", "_left_product", "_continuous", "_MIN_FIT_SAMPLES",
                 "Method", "FrameName"):
        assert hasattr(m, name), name
    assert {"ToolUseModel", "LearnedSegment", "learn", "load_model", "DEFAULT_DT", "FRAMES",
            "METHODS", "MODEL_SCHEMA_VERSION", "check_method"} <= set(m.__all__)


def test_the_learning_core_does_not_import_mujoco() -> None:
    code = ("import sys, tooluse.model, tooluse.plan; "
            "from tooluse.synthetic import synthetic_demo; "
            "m = tooluse.model.ToolUseModel.learn(synthetic_demo('drill').demo); "
            "m.plan(m.action_point); "
            "bad = [k for k in sys.modules if k.split('.')[0] == 'mujoco' or "
            "k.startswith('tooluse.sim')]; assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True)
