"""The planning collision model is the simulator's collision geometry, posed by joints."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tooluse._schema import ARMS, TOOLS
from tooluse.errors import ValidationError
from tooluse.sim.collision import (
    ARM_MARGIN,
    BODY_MARGIN,
    FINGER_TOOL_MARGIN,
    MARGINS,
    TABLE_MARGIN,
    TOOL_MARGIN,
    TOOL_TABLE_MARGIN,
    build_collision_model,
)
from tooluse.sim.robot import NEUTRAL_Q, finger_positions
from tooluse.sim.scene import build_scene
from tooluse.sim.teacher import seen_action_point

#: m, how far Baxter's visual link meshes stick out of the union of their own body's
#: collision cylinders (robosuite's proxies) at most. Measured: 14.96 cm, the upper
#: shoulder's S0 mesh (its housing below the s0 cylinder; 9.4 cm even against every
#: right-arm and torso proxy); lower forearm 11.7 cm, right upper forearm 12.2 cm (left
#: 8.9 cm: robosuite's right_upper_forearm_col is 0.1036 m half-long, the left 0.136 m),
#: shoulder 8.2 cm, upper elbow 7.6 cm, wrist 5.7 cm, lower elbow 5.5 cm. The planner's
#: margins (1-2 cm) are kept to the proxies, not to these meshes.
MESH_SLACK = 0.16

_GEOM = mujoco.mjtGeom


@pytest.fixture(scope="module", params=TOOLS)
def scene_and_model(request):
    tool = request.param
    scene = build_scene(tool, "right", seen_action_point(tool))
    return scene, build_collision_model(scene)


def _collision_geoms(model: mujoco.MjModel) -> list[int]:
    return [g for g in range(model.ngeom) if model.geom_contype[g] or model.geom_conaffinity[g]]


def _random_q(model: mujoco.MjModel, arm: str, rng: np.random.Generator) -> np.ndarray:
    ids = [model.joint(f"{arm}_{j}").id for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")]
    lo, hi = model.jnt_range[ids, 0], model.jnt_range[ids, 1]
    return rng.uniform(lo, hi)


def _pose_sim(scene, q: dict, openings: dict) -> None:
    d, names = scene.data, scene.names
    for arm in ARMS:
        d.qpos[names.arm_qpos[arm]] = q[arm]
        d.qpos[names.finger_qpos[arm]] = finger_positions(openings[arm])
    mujoco.mj_kinematics(scene.model, d)


def test_every_simulator_collision_geom_has_its_counterpart(scene_and_model) -> None:
    scene, cm = scene_and_model
    sim, plan = scene.model, cm.model
    sim_names = {sim.geom(g).name for g in _collision_geoms(sim)}
    plan_names = {plan.geom(g).name for g in _collision_geoms(plan)}
    assert "" not in sim_names, "an unnamed collision geom cannot be matched"
    assert sim_names == plan_names
    for name in sorted(sim_names):
        a, b = sim.geom(name), plan.geom(name)
        assert int(a.type[0]) == int(b.type[0]), name
        np.testing.assert_allclose(a.size, b.size, rtol=0, atol=1e-12, err_msg=name)
        assert (int(a.contype[0]), int(a.conaffinity[0])) == (
            int(b.contype[0]), int(b.conaffinity[0])), name
    # every collision geom is in a group, no visual geom is left
    assert all(cm.geom_group[g] is not None for g in range(plan.ngeom))
    assert not any(plan.geom_type[g] == _GEOM.mjGEOM_MESH for g in range(plan.ngeom))


def test_geoms_are_where_the_simulator_puts_them_at_the_same_joints(scene_and_model) -> None:
    scene, cm = scene_and_model
    sim, plan = scene.model, cm.model
    rng = np.random.default_rng(3)
    names = [sim.geom(g).name for g in _collision_geoms(sim)
             if not sim.geom(g).name.startswith("tool/")]
    configs = [({a: NEUTRAL_Q[a] for a in ARMS}, {"left": 1.0, "right": 0.0})]
    configs += [({a: _random_q(sim, a, rng) for a in ARMS},
                 {a: float(rng.uniform()) for a in ARMS}) for _ in range(4)]
    try:
        for q, openings in configs:
            _pose_sim(scene, q, openings)
            cm.set_state(q, openings)
            for name in names:
                gs, gp = sim.geom(name).id, plan.geom(name).id
                np.testing.assert_allclose(cm.data.geom_xpos[gp], scene.data.geom_xpos[gs],
                                           rtol=0, atol=1e-9, err_msg=name)
                np.testing.assert_allclose(cm.data.geom_xmat[gp], scene.data.geom_xmat[gs],
                                           rtol=0, atol=1e-9, err_msg=name)
    finally:
        scene.reset()


def test_the_held_tool_is_where_the_soft_weld_holds_it(scene_and_model) -> None:
    scene, cm = scene_and_model
    scene.reset()
    d = scene.data
    q = {a: d.qpos[scene.names.arm_qpos[a]].copy() for a in ARMS}
    cm.set_state(q)
    tool = [g for g in _collision_geoms(scene.model)
            if scene.model.geom(g).name.startswith("tool/")]
    assert len(tool) >= 2
    assert sorted(cm.geoms("tool")) == sorted(cm.model.geom(scene.model.geom(g).name).id
                                               for g in tool)
    for g in tool:
        name = scene.model.geom(g).name
        gp = cm.model.geom(name).id
        gap = float(np.linalg.norm(cm.data.geom_xpos[gp] - d.geom_xpos[g]))
        assert gap < 1e-3, f"{name} is {gap * 1000:.2f} mm from the simulator's"
    # the tool moves with the tool arm's grip body in the model
    q2 = dict(q)
    q2["right"] = q["right"] + 0.2
    before = cm.data.geom_xpos[cm.geoms("tool")].copy()
    cm.set_state(q2)
    assert np.linalg.norm(cm.data.geom_xpos[cm.geoms("tool")] - before, axis=1).min() > 0.01


def _sdf(geom_type: int, size: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Signed distance of points ``p`` (n, 3), in the geom's frame, to the primitive."""
    if geom_type == _GEOM.mjGEOM_SPHERE:
        return np.linalg.norm(p, axis=1) - size[0]
    if geom_type == _GEOM.mjGEOM_CAPSULE:
        z = np.clip(p[:, 2], -size[1], size[1])
        return np.linalg.norm(p - np.stack([0 * z, 0 * z, z], axis=1), axis=1) - size[0]
    if geom_type == _GEOM.mjGEOM_CYLINDER:
        d = np.stack([np.linalg.norm(p[:, :2], axis=1) - size[0], np.abs(p[:, 2]) - size[1]],
                     axis=1)
    elif geom_type == _GEOM.mjGEOM_BOX:
        d = np.abs(p) - size[:3]
    else:
        raise AssertionError(f"no signed distance for geom type {geom_type}")
    outside = np.linalg.norm(np.maximum(d, 0.0), axis=1)
    return outside + np.minimum(d.max(axis=1), 0.0)


def test_sdf_of_the_primitives() -> None:
    p = np.array([[0.0, 0.0, 0.0], [0.3, 0.0, 0.0], [0.0, 0.0, 0.5], [0.3, 0.0, 0.5]])
    cyl = _sdf(_GEOM.mjGEOM_CYLINDER, np.array([0.1, 0.2, 0.0]), p)
    np.testing.assert_allclose(cyl, [-0.1, 0.2, 0.3, np.hypot(0.2, 0.3)])
    box = _sdf(_GEOM.mjGEOM_BOX, np.array([0.1, 0.1, 0.2]), p)
    np.testing.assert_allclose(box, [-0.1, 0.2, 0.3, np.hypot(0.2, 0.3)])
    sph = _sdf(_GEOM.mjGEOM_SPHERE, np.array([0.1, 0.0, 0.0]), p)
    np.testing.assert_allclose(sph, [-0.1, 0.2, 0.4, np.hypot(0.3, 0.5) - 0.1])


def _mesh_excess(scene) -> dict[str, float]:
    """Per arm link body: the largest distance of a visual mesh vertex outside the union of
    the body's collision primitives (world frame, at the scene's current pose)."""
    m, d = scene.model, scene.data
    out = {}
    for b in range(m.nbody):
        if scene.body_groups[b] not in ("left_arm", "right_arm"):
            continue
        geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] == b]
        meshes = [g for g in geoms if m.geom_type[g] == _GEOM.mjGEOM_MESH]
        prims = [g for g in geoms if m.geom_contype[g] or m.geom_conaffinity[g]]
        if not meshes:
            continue
        assert prims, f"{m.body(b).name} has a visual mesh but no collision geom"
        verts = []
        for g in meshes:
            mid = int(m.geom_dataid[g])
            adr, num = int(m.mesh_vertadr[mid]), int(m.mesh_vertnum[mid])
            local = m.mesh_vert[adr: adr + num].astype(np.float64)
            verts.append(d.geom_xpos[g] + local @ d.geom_xmat[g].reshape(3, 3).T)
        world = np.concatenate(verts)
        dist = np.full(len(world), np.inf)
        for g in prims:
            local = (world - d.geom_xpos[g]) @ d.geom_xmat[g].reshape(3, 3)
            dist = np.minimum(dist, _sdf(int(m.geom_type[g]), m.geom_size[g], local))
        out[m.body(b).name] = float(max(dist.max(), 0.0))
    return out


def test_link_meshes_lie_within_their_collision_proxies_plus_a_slack() -> None:
    scene = build_scene("glue-pen", "right", seen_action_point("glue-pen"))
    excess = _mesh_excess(scene)
    assert len(excess) == 14, sorted(excess)  # 7 links per arm carry a mesh
    worst = max(excess, key=excess.get)
    report = ", ".join(f"{k}: {v * 100:.2f} cm" for k, v in sorted(excess.items()))
    assert excess[worst] < MESH_SLACK, (
        f"{worst}'s mesh is {excess[worst] * 100:.2f} cm outside its proxies (slack "
        f"{MESH_SLACK * 100:.1f} cm); all: {report}"
    )
    # the two arms are mirror images (but for robosuite's shorter right upper-forearm
    # cylinder): the same excess per link
    for name, v in excess.items():
        if name.startswith("right_") and name != "right_upper_forearm":
            assert v == pytest.approx(excess["left_" + name[len("right_"):]], abs=2e-3), name


def test_margins_hold_at_neutral_for_every_tool(scene_and_model) -> None:
    scene, cm = scene_and_model
    cm.set_state({a: NEUTRAL_Q[a] for a in ARMS}, {"left": 1.0, "right": 0.0})
    for arm in (None, *ARMS):
        found = cm.clearances(arm, phase="free")
        classes = {c.pair_class for c in found}
        want = {"body", "arm", "table", "tool"} | ({"tool_table"} if arm != "left" else set())
        assert want == classes, (arm, classes)
        for c in found:
            assert c.margin == MARGINS[c.pair_class]
            assert c.distance >= c.margin, (
                f"{scene.tool}: {c.body_a} and {c.body_b} at {c.distance * 1000:.1f} mm "
                f"< {c.pair_class} margin {c.margin * 1000:.0f} mm at neutral"
            )
            assert not c.violated


def test_margin_constants_are_ordered() -> None:
    assert BODY_MARGIN == MARGINS["body"] and ARM_MARGIN == MARGINS["arm"]
    assert TOOL_MARGIN == MARGINS["tool"] and TABLE_MARGIN == MARGINS["table"]
    assert TOOL_TABLE_MARGIN == MARGINS["tool_table"]
    assert 0 <= TOOL_TABLE_MARGIN <= FINGER_TOOL_MARGIN < TOOL_MARGIN <= ARM_MARGIN


def test_a_clearance_below_zero_is_a_penetration(scene_and_model) -> None:
    _, cm = scene_and_model
    # the tool arm's elbow driven into the head (a pose plain IK produces for the drill)
    q = {"left": NEUTRAL_Q["left"], "right": np.array([1.0, -0.99, -0.06, 1.49, 0.04, 1.08,
                                                       0.4])}
    q["right"][0] = 1.7
    cm.set_state(q)
    body = {c.pair_class: c for c in cm.clearances("right")}["body"]
    assert body.violated and body.distance < 0
    assert "right" in body.body_a + body.body_b
    assert body.to_dict()["distance"] == body.distance


def test_pair_sets_by_phase(scene_and_model) -> None:
    _, cm = scene_and_model
    free = {ps.pair_class: ps for ps in cm.pair_sets("left", "free")}
    assert set(free) >= {"body", "table", "arm", "tool"}
    fingers = set(cm.geoms("left_gripper", fingers=True))
    tool = set(cm.geoms("tool"))
    assert fingers and tool and fingers.isdisjoint(cm.geoms("left_gripper", fingers=False))

    def finger_tool_margins(phase: str) -> set[float]:
        return {ps.margin for ps in cm.pair_sets("left", phase) if ps.pair_class == "tool"
                for g1, g2 in ps.pairs if {g1, g2} & fingers and {g1, g2} & tool}

    assert finger_tool_margins("free") == {TOOL_MARGIN}
    assert finger_tool_margins("approach") == {FINGER_TOOL_MARGIN}
    assert finger_tool_margins("press") == set()  # the fingers close on the tool
    with pytest.raises(ValidationError, match="phase"):
        cm.pair_sets("left", "pressing")


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_pair_prefilter_never_drops_a_pair_within_reach(seed: int) -> None:
    """The candidates hold every pair that mj_geomDistance puts within its reach."""
    import mujoco

    from tooluse.sim.collision import PairArrays

    cm = build_collision_model(build_scene("drill", "right", seen_action_point("drill")))
    rng = np.random.default_rng(seed)
    q = {arm: NEUTRAL_Q[arm] + rng.uniform(-0.8, 0.8, 7) for arm in ("left", "right")}
    cm.set_state(q, {"left": float(rng.uniform()), "right": 0.0})
    sets = [ps for arm in ("left", "right") for phase in ("free", "press")
            for ps in cm.pair_sets(arm, phase)]
    arrays = PairArrays(cm.model, sets)
    fromto = np.empty(6)
    near = arrays.candidates(cm.data)
    within = np.array([mujoco.mj_geomDistance(cm.model, cm.data, int(a), int(b), 10.0, fromto)
                       for a, b in zip(arrays.g1, arrays.g2, strict=True)]) < arrays.reach
    assert np.all(near[within])


def test_the_tool_radius_covers_every_part_shape() -> None:
    # regression: the transit radii of a spec tool with a sphere part (the stapler's pivot)
    # raised IndexError (only boxes and cylinders were measured)
    from pathlib import Path

    from tooluse.sim.collision import tool_radius
    from tooluse.sim.executor import transit_radii
    from tooluse.sim.toolspec import load_tool_spec

    spec = load_tool_spec(Path(__file__).parent / "data" / "stapler.toml")
    assert {p.kind for p in spec.collision_parts} >= {"sphere"}
    r = tool_radius(spec)
    assert r == spec.radius_about_button() and 0.05 < r < 0.5
    scene = build_scene(spec, "right")
    assert transit_radii(scene)[0] == max(r, 0.06)
    for tool in TOOLS:
        built_in = build_scene(tool, "right").tool_spec
        assert tool_radius(built_in) == built_in.radius_about_button()
