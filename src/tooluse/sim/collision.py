"""The collision model for planning: one kinematic copy of the scene, primitives only.

The planner (collision-aware IK, :func:`tooluse.sim.plan_check.check_plan`, the teacher's
clearance check) needs the geometry the simulator collides with, posed by joint angles
alone, without physics. :func:`build_collision_model` derives it from the *same* scene
description the simulator is built from (:func:`tooluse.sim.robot.build_robot_spec`, the
scene's table, workpiece and tool), so it is never a hand-kept copy:

* every collision geom of the simulated scene is kept as it is (Baxter's link cylinders,
  the head spheres, the torso and pedestal boxes, both grippers with their fingers, the
  table, the workpiece and the tool's primitives), and every visual mesh is dropped;
* the held tool becomes a rigid child of the holding arm's grip body at
  ``grip_from_tool`` (the simulator welds it there), so it moves with that arm;
* the joints are the 14 arm joints, the 4 finger joints and the button's slide.

Geoms are sorted into the scene's collision groups (:data:`tooluse.sim.scene.GROUPS`);
the pairs the planner keeps apart, and by how much, are the named margins below. All
distances are MuJoCo's signed ``mj_geomDistance`` (negative when penetrating).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from tooluse._schema import ARMS, check_arm, other_arm
from tooluse.errors import SimulationError, ValidationError
from tooluse.frames import FloatArray, Pose
from tooluse.sim import native
from tooluse.sim.robot import ARM_JOINTS, FINGER_JOINTS, GRIP_BODY, build_robot_spec

#: m, an arm (links, gripper and a held tool) and Baxter's head, torso and pedestal.
BODY_MARGIN = 0.02
#: m, one arm (with its gripper and a held tool) and the other arm with its gripper.
ARM_MARGIN = 0.02
#: m, the button arm and the held tool outside the interaction (and always for the arm's
#: links and gripper base: only the fingers may touch the tool, and only while pressing).
TOOL_MARGIN = 0.01
#: m, the pressing fingers and the tool's body (not its button) during the interaction.
FINGER_TOOL_MARGIN = 0.003
#: m, the arms and the table or workpiece.
TABLE_MARGIN = 0.01
#: m, the held tool and the table or workpiece (the tool's tip works 1-2 cm above P).
TOOL_TABLE_MARGIN = 0.003
#: m, pairs farther apart than their margin plus this are not constrained in a tick.
DETECTION_DISTANCE = 0.06

#: Where the button arm is in its press primitives: outside them, approaching or leaving
#: the button (``before``/``after``), pressing (``during``).
INTERACTION_PHASES = ("free", "approach", "press")
#: Names of the pair classes, in the order they are reported.
PAIR_CLASSES = ("body", "arm", "tool", "table", "tool_table")


#: The margins by name (what :meth:`CollisionModel.with_margins` can change):
#: ``arm_press`` is the grippers' margin while pressing, ``finger_tool`` the fingers' to the
#: tool's body near the press.
MARGINS: Mapping[str, float] = {
    "body": BODY_MARGIN,
    "arm": ARM_MARGIN,
    "arm_press": TOOL_MARGIN,
    "tool": TOOL_MARGIN,
    "finger_tool": FINGER_TOOL_MARGIN,
    "table": TABLE_MARGIN,
    "tool_table": TOOL_TABLE_MARGIN,
}


#: m, how far beyond its reach a pair's box bound (:func:`half_extents`) must be for the
#: compiled rows' pre-filter to drop it: far above the error of MuJoCo's convex distances,
#: so a dropped pair's ``mj_geomDistance`` would have returned its reach and dropping it
#: changes nothing (tests/sim/test_prefilter_identity.py).
BOX_SLACK = 1e-4


def half_extents(model: mujoco.MjModel) -> FloatArray:
    """(ngeom, 3) half sizes of a box about each geom's frame that holds the geom: exact for
    boxes, cylinders, capsules, spheres and ellipsoids, the bounding sphere's cube for any
    other type (planes, unbounded, are never given to a box bound)."""
    half = np.repeat(model.geom_rbound[:, None], 3, axis=1).astype(float)
    g = mujoco.mjtGeom
    box, ellipsoid, cylinder = int(g.mjGEOM_BOX), int(g.mjGEOM_ELLIPSOID), int(g.mjGEOM_CYLINDER)
    capsule, sphere = int(g.mjGEOM_CAPSULE), int(g.mjGEOM_SPHERE)
    for i, (kind, size) in enumerate(zip(model.geom_type.tolist(), model.geom_size, strict=True)):
        if kind in (box, ellipsoid):
            half[i] = size
        elif kind == cylinder:
            half[i] = (size[0], size[0], size[1])
        elif kind == capsule:
            half[i] = (size[0], size[0], size[1] + size[0])
        elif kind == sphere:
            half[i] = size[0]
    return half


@dataclass(frozen=True)
class PairSet:
    """Geom pairs of one class with the margin the planner keeps between them."""

    pair_class: str
    margin: float
    pairs: tuple[tuple[int, int], ...]


class PairArrays:
    """The pairs of some pair sets as arrays, with a cheap pre-filter.

    :meth:`candidates` marks the pairs that may be within ``margin +
    DETECTION_DISTANCE`` in a pose: bounding spheres for bounded geoms, the other geom's
    height over the plane for pairs with a plane (the floor). Only those need the exact
    ``mj_geomDistance``.
    """

    def __init__(self, model: mujoco.MjModel, pair_sets: Sequence[PairSet]) -> None:
        pairs = [p for ps in pair_sets for p in ps.pairs]
        arr = np.array(pairs, dtype=np.int64).reshape(-1, 2)
        self.g1, self.g2 = arr[:, 0].copy(), arr[:, 1].copy()
        self.margin = np.array([ps.margin for ps in pair_sets for _ in ps.pairs], dtype=float)
        self.pair_class = [ps.pair_class for ps in pair_sets for _ in ps.pairs]
        self.reach = self.margin + DETECTION_DISTANCE
        #: a pair is in reach when its distance is below this (its reach, less round-off)
        self.cut = self.reach - 1e-12
        rbound = model.geom_rbound
        self._bounded = (rbound[self.g1] > 0) & (rbound[self.g2] > 0)
        self._rsum = rbound[self.g1] + rbound[self.g2] + self.reach
        plane = model.geom_type == mujoco.mjtGeom.mjGEOM_PLANE
        self._plane_k = np.flatnonzero(plane[self.g1] & ~plane[self.g2])
        self._plane_geom = self.g1[self._plane_k]
        self._plane_other = self.g2[self._plane_k]
        self._plane_reach = rbound[self._plane_other] + self.reach[self._plane_k]
        # what candidates() reads every call, computed once (the same values)
        self._unbounded = ~self._bounded
        self._rsum2 = self._rsum**2
        self._plane_normal = (self._plane_geom[:, None] * 9 + np.array([2, 5, 8])).ravel()
        self._x1 = np.empty((len(self.g1), 3))
        self._x2 = np.empty((len(self.g1), 3))
        self._lists: tuple[list[int], list[int], list[float], list[str], list[int]] | None = None
        self._native: native.NativePairs | bool | None = False  # False: not built yet

    def __len__(self) -> int:
        return len(self.g1)

    def lists(self) -> tuple[list[int], list[int], list[float], list[str], list[int]]:
        """``g1``, ``g2``, ``reach`` and the pair classes as Python lists, and the index of
        each class's first pair (cached: the per-pair loops read these)."""
        if self._lists is None:
            first: dict[str, int] = {}
            for k, cls in enumerate(self.pair_class):
                first.setdefault(cls, k)
            self._lists = (self.g1.tolist(), self.g2.tolist(), self.reach.tolist(),
                           list(self.pair_class), sorted(first.values()))
        return self._lists

    def native_pairs(self, model: mujoco.MjModel) -> native.NativePairs | None:
        """The compiled closest-pair query of these pairs (None where the compiled code is
        not available: :func:`tooluse.sim.native.status`)."""
        if self._native is False:
            self._native = None
            if native.available() and len(self.g1):
                order = list(dict.fromkeys(self.pair_class))
                index = np.array([order.index(c) for c in self.pair_class], dtype=np.int32)
                moves = np.zeros(model.nbody, dtype=bool)
                self._native = native.NativePairs(model, self.native_arrays(model, moves),
                                                  index)
        return self._native if isinstance(self._native, native.NativePairs) else None

    def native_arrays(self, model: mujoco.MjModel, moves: np.ndarray) -> dict[str, np.ndarray]:
        """The pairs' constant arrays for the compiled rows (:mod:`tooluse.sim.native`):
        geoms, bodies, whether each body moves (``moves``, per body), the pre-filter's kind
        (0 bounded, 1 unbounded, 2 above a plane) and bounds, reaches and margins."""
        n = len(self.g1)
        kind = np.where(self._bounded, 0, 1).astype(np.uint8)
        kind[self._plane_k] = 2
        plane_reach = np.zeros(n)
        plane_reach[self._plane_k] = self._plane_reach
        half = half_extents(model)
        rbound = model.geom_rbound
        b1, b2 = model.geom_bodyid[self.g1], model.geom_bodyid[self.g2]
        out = {
            "g1": self.g1, "g2": self.g2, "b1": b1, "b2": b2,
            "mv1": moves[b1], "mv2": moves[b2], "kind": kind,
            "reach": self.reach, "cut": self.cut,
            "margin": self.margin, "rsum2": self._rsum2, "plane_reach": plane_reach,
            "far": self.reach + BOX_SLACK, "h1": half[self.g1], "h2": half[self.g2],
            "rb1": rbound[self.g1], "rb2": rbound[self.g2],
        }
        ints = {"g1", "g2", "b1", "b2"}
        flags = {"mv1", "mv2", "kind"}
        return {k: np.ascontiguousarray(v, dtype=np.int32 if k in ints else
                                        np.uint8 if k in flags else np.float64)
                for k, v in out.items()}

    def candidates(self, data: mujoco.MjData) -> np.ndarray:
        """Boolean mask of the pairs that may be within their ``reach`` in ``data``'s pose."""
        xpos = data.geom_xpos
        # the centres' differences into scratch buffers (no per-call arrays)
        diff = np.subtract(xpos.take(self.g1, axis=0, out=self._x1),
                           xpos.take(self.g2, axis=0, out=self._x2), out=self._x1)
        near = self._unbounded | (np.einsum("ij,ij->i", diff, diff) <= self._rsum2)
        if len(self._plane_k):
            # the planes' z axes: columns 2 of their rotation matrices
            normal = data.geom_xmat.reshape(-1).take(self._plane_normal).reshape(-1, 3)
            rel = xpos[self._plane_other] - xpos[self._plane_geom]
            near[self._plane_k] = np.einsum("ij,ij->i", normal, rel) <= self._plane_reach
        return near


@dataclass(frozen=True)
class Clearance:
    """The closest pair of one class: signed distance (m) and the two bodies."""

    pair_class: str
    distance: float
    body_a: str
    body_b: str
    margin: float

    @property
    def violated(self) -> bool:
        return self.distance < self.margin

    def to_dict(self) -> dict[str, object]:
        return {
            "pair_class": self.pair_class,
            "distance": float(self.distance),
            "body_a": self.body_a,
            "body_b": self.body_b,
            "margin": float(self.margin),
        }


@dataclass
class CollisionModel:
    """A kinematic copy of a scene's collision geometry (see the module docstring)."""

    model: mujoco.MjModel
    data: mujoco.MjData
    tool_arm: str
    has_tool: bool
    #: collision group of every geom (None: not a collision geom)
    geom_group: tuple[str | None, ...]
    #: qpos addresses per arm (7,), and of the fingers (2,) per arm
    arm_qpos: Mapping[str, np.ndarray]
    arm_dof: Mapping[str, np.ndarray]
    finger_qpos: Mapping[str, np.ndarray]
    _pairs: dict[tuple[str, str], tuple[PairSet, ...]] = field(default_factory=dict, repr=False)
    _arrays: dict[tuple[object, ...], PairArrays] = field(default_factory=dict, repr=False)
    margins: Mapping[str, float] = field(default_factory=lambda: dict(MARGINS))

    def with_margins(self, **margins: float) -> CollisionModel:
        """A copy (same geometry, own pose) whose named margins (:data:`MARGINS`) differ."""
        unknown = set(margins) - set(MARGINS)
        if unknown:
            raise ValidationError(
                f"unknown margin names {sorted(unknown)}; use some of {sorted(MARGINS)}"
            )
        for name, value in margins.items():
            if not (np.isfinite(value) and -0.01 <= value <= 0.2):
                raise ValidationError(
                    f"margin {name!r} is {value!r}; pass metres between -0.01 and 0.2"
                )
        data = mujoco.MjData(self.model)
        data.qpos[:] = self.data.qpos
        mujoco.mj_kinematics(self.model, data)
        return CollisionModel(self.model, data, self.tool_arm, self.has_tool, self.geom_group,
                              self.arm_qpos, self.arm_dof, self.finger_qpos,
                              margins={**self.margins, **margins})

    @property
    def button_arm(self) -> str:
        return other_arm(self.tool_arm)

    def geoms(self, *groups: str, fingers: bool | None = None) -> list[int]:
        """Collision geoms of ``groups``; ``fingers`` True/False keeps only/drops finger geoms."""
        out = []
        for g, group in enumerate(self.geom_group):
            if group in groups:
                if fingers is not None and self._is_finger(g) != fingers:
                    continue
                out.append(g)
        return out

    def _is_button(self, geom: int) -> bool:
        name = self.model.body(int(self.model.geom_bodyid[geom])).name
        return "button" in name

    def _is_finger(self, geom: int) -> bool:
        name = self.model.body(int(self.model.geom_bodyid[geom])).name
        return "finger" in name

    def pair_sets(self, arm: str, phase: str = "free") -> tuple[PairSet, ...]:
        """The pairs kept apart while ``arm`` moves (the other arm stands still).

        ``phase`` is where the button arm is in its press primitives
        (:data:`INTERACTION_PHASES`): ``"free"`` outside them; ``"approach"`` (before and
        after the press) lets its fingers touch the button and come within
        :data:`FINGER_TOOL_MARGIN` of the tool's body, and the two grippers within
        :data:`TOOL_MARGIN` of each other instead of :data:`ARM_MARGIN`; ``"press"``
        (the hold) also lets the fingers close on the tool's body around the button. The
        arm's links and gripper body always keep :data:`TOOL_MARGIN` from the tool.
        """
        check_arm("arm", arm)
        if phase not in INTERACTION_PHASES:
            raise ValidationError(
                f"phase must be one of {list(INTERACTION_PHASES)}, got {phase!r}"
            )
        key = (arm, phase)
        if key not in self._pairs:
            self._pairs[key] = self._build_pairs(arm, phase)
        return self._pairs[key]

    def _build_pairs(self, arm: str, phase: str) -> tuple[PairSet, ...]:
        interaction = phase != "free"
        other = other_arm(arm)
        links = self.geoms(f"{arm}_arm")
        gripper = self.geoms(f"{arm}_gripper")
        other_links = self.geoms(f"{other}_arm")
        other_gripper = self.geoms(f"{other}_gripper")
        tool = self.geoms("tool") if self.has_tool else []
        holds = self.has_tool and arm == self.tool_arm
        moving = links + gripper + (tool if holds else [])
        table = self.geoms("table", "workpiece")
        m = self.model
        mg = self.margins
        sets = [
            PairSet("body", mg["body"], tuple(_product(m, moving, self.geoms("torso")))),
            PairSet("table", mg["table"], tuple(_product(m, links + gripper, table))),
        ]
        if holds:
            sets.append(PairSet("tool_table", mg["tool_table"], tuple(_product(m, tool, table))))
        # the two arms; while the button arm presses, the grippers may come as close as the
        # tool's margin (the button sits where the other hand holds the tool)
        near = _product(m, gripper, other_gripper) if interaction else []
        far = sorted(set(_product(m, links + gripper, other_links + other_gripper)) - set(near))
        sets.append(PairSet("arm", mg["arm"], tuple(far)))
        if near:
            sets.append(PairSet("arm", mg["arm_press"], tuple(near)))
        # the button arm and the held tool, whichever of the two arms moves; only the
        # pressing fingers may touch it, and only in the interaction
        if tool:
            presser = self.button_arm
            near_tool = self.geoms(f"{presser}_arm", f"{presser}_gripper",
                                   fingers=False if interaction else None)
            sets.append(PairSet("tool", mg["tool"], tuple(_product(m, near_tool, tool))))
            if phase == "approach":
                fingers = self.geoms(f"{presser}_gripper", fingers=True)
                body = [g for g in tool if not self._is_button(g)]
                sets.append(PairSet("tool", mg["finger_tool"],
                                    tuple(_product(m, fingers, body))))
        return tuple(s for s in sets if s.pairs)

    # ------------------------------------------------------------------ posing
    def set_state(
        self,
        q: Mapping[str, FloatArray],
        openings: Mapping[str, float] | None = None,
    ) -> None:
        """Pose the model: ``q[arm]`` (7,) joint angles, gripper openings 0..1 (default open
        for an arm without a tool, closed on the tool for the tool arm)."""
        from tooluse.sim.robot import finger_positions

        d = self.data
        for arm in ARMS:
            if arm in q:
                d.qpos[self.arm_qpos[arm]] = np.asarray(q[arm], dtype=np.float64)
            if openings is not None and arm in openings:
                d.qpos[self.finger_qpos[arm]] = finger_positions(float(openings[arm]))
        mujoco.mj_kinematics(self.model, d)

    def clearances(
        self,
        arm: str | None = None,
        phase: str = "free",
        pair_classes: Sequence[str] | None = None,
    ) -> list[Clearance]:
        """Closest pair per class in the current pose (:meth:`set_state`).

        ``arm`` None: the union over both arms' pair sets (what a whole-robot check needs).
        A class whose pairs are all farther than their margin plus
        :data:`DETECTION_DISTANCE` reports that bound.
        """
        arms = ARMS if arm is None else (check_arm("arm", arm),)
        key = (arms, phase, tuple(pair_classes) if pair_classes is not None else None)
        arrays = self._arrays.get(key)
        if arrays is None:
            seen: set[tuple[int, int]] = set()
            sets = []
            for a in arms:
                for ps in self.pair_sets(a, phase):
                    if pair_classes is not None and ps.pair_class not in pair_classes:
                        continue
                    fresh = tuple(p for p in ps.pairs if p not in seen)
                    seen.update(fresh)
                    if fresh:
                        sets.append(PairSet(ps.pair_class, ps.margin, fresh))
            arrays = self._arrays[key] = PairArrays(self.model, sets)
        g1, g2, _reach, classes, _first = arrays.lists()
        compiled = arrays.native_pairs(self.model)
        if compiled is not None:  # the same loop in C (tests/sim/test_native_rows.py)
            best = {classes[k]: (dist, k) for _c, dist, k in
                    compiled.closest(self.data, arrays.candidates(self.data))}
        else:
            best = self._closest_python(arrays)
        out = {}
        for cls, (dist, k) in best.items():
            out[cls] = Clearance(cls, dist, self._body_name(g1[k]), self._body_name(g2[k]),
                                 float(arrays.margin[k]))
        return [out[c] for c in PAIR_CLASSES if c in out]

    def _closest_python(self, arrays: PairArrays) -> dict[str, tuple[float, int]]:
        """:meth:`clearances`' query in Python: per class the smallest distance and its
        pair."""
        # only the pairs the pre-filter keeps need the exact distance; in a loop over every
        # pair in order, a class's first pair enters (at its bound when it is not near),
        # later pairs that are not near are skipped and only strictly closer ones replace
        # the entry: so the near pairs and each class's first pair give the same result
        g1, g2, reach, classes, first = arrays.lists()
        near = arrays.candidates(self.data)
        todo = np.flatnonzero(near).tolist()
        todo = sorted(set(todo).union(first)) if first else todo
        best: dict[str, tuple[float, int]] = {}
        fromto = np.empty(6)
        model, data = self.model, self.data
        geom_distance = mujoco.mj_geomDistance
        for k in todo:
            cls = classes[k]
            if near[k]:
                dist = float(geom_distance(model, data, g1[k], g2[k], reach[k], fromto))
            elif cls in best:
                continue
            else:
                dist = reach[k]
            c = best.get(cls)
            if c is None or dist < c[0]:
                best[cls] = (dist, k)
        return best

    def _body_name(self, geom: int) -> str:
        return str(self.model.body(int(self.model.geom_bodyid[geom])).name)


def tool_radius(spec: object) -> float:
    """Radius (m) of the smallest sphere about the button's rest position that holds the
    whole tool: every corner of every collision part's bounding box, in the tool frame
    (:meth:`~tooluse.sim.toolspec.ToolSpec.radius_about_button`, for every part shape).

    This is the tool's extent as seen from where the button arm presses it; the teacher
    records it as the demonstration's ``release_clearance`` (the return that follows the
    tool follows it while the hand is within this distance of where it pressed).
    """
    return float(spec.radius_about_button())  # type: ignore[attr-defined]


def _product(model: mujoco.MjModel, a: Sequence[int], b: Sequence[int]) -> list[tuple[int, int]]:
    """Pairs of geoms from ``a`` x ``b`` that can collide (as mink filters them: not on one
    rigid body, not parent and child, contype/conaffinity compatible)."""
    weld = model.body_weldid
    parent = model.body_parentid
    out = set()
    for g1 in a:
        for g2 in b:
            if g1 == g2:
                continue
            b1, b2 = int(model.geom_bodyid[g1]), int(model.geom_bodyid[g2])
            w1, w2 = int(weld[b1]), int(weld[b2])
            if w1 == w2:
                continue
            if w1 == int(weld[parent[w2]]) or w2 == int(weld[parent[w1]]):
                continue
            ok = (model.geom_contype[g1] & model.geom_conaffinity[g2]) or (
                model.geom_contype[g2] & model.geom_conaffinity[g1]
            )
            if ok:
                out.add((min(g1, g2), max(g1, g2)))
    return sorted(out)


def _strip_visuals(spec: mujoco.MjSpec) -> None:
    for geom in list(spec.geoms):
        if geom.type == mujoco.mjtGeom.mjGEOM_MESH or not (geom.contype or geom.conaffinity):
            spec.delete(geom)
    for mesh in list(spec.meshes):
        spec.delete(mesh)
    for geom in spec.geoms:
        geom.material = ""
    for kind in ("materials", "textures", "actuators", "excludes", "cameras", "lights"):
        for element in list(getattr(spec, kind)):
            spec.delete(element)


def build_collision_model(scene: object) -> CollisionModel:
    """The planning copy of ``scene`` (a :class:`tooluse.sim.scene.Scene`)."""
    from tooluse.sim.scene import Scene, SceneOptions

    if not isinstance(scene, Scene):
        raise ValidationError(f"scene must be a tooluse.sim.scene.Scene, got {scene!r}")
    opt = scene.options
    plain = SceneOptions(**{**opt.__dict__, "marker_texture": None})
    return _collision_model_cached(scene.tool, scene.tool_arm, scene.action_point, plain,
                                   scene.tool_spec)


def _collision_model_cached(
    tool: str | None, tool_arm: str, action_point: Pose, options: object, tool_spec: object
) -> CollisionModel:
    key = (tool, tool_arm, tuple(np.round(action_point.position, 12)),
           tuple(np.round(action_point.quaternion, 12)), options, id(tool_spec))
    hit = _CACHE.get(key)
    if hit is not None:
        return _fresh(hit)
    cm = _build(tool, tool_arm, action_point, options, tool_spec)
    if len(_CACHE) >= 8:
        _CACHE.pop(next(iter(_CACHE)))
    _CACHE[key] = cm
    return _fresh(cm)


_CACHE: dict[tuple[object, ...], CollisionModel] = {}


def _fresh(cm: CollisionModel) -> CollisionModel:
    """A copy that shares the compiled model and pair sets but has its own data."""
    data = mujoco.MjData(cm.model)
    data.qpos[:] = cm.data.qpos
    mujoco.mj_kinematics(cm.model, data)
    return CollisionModel(cm.model, data, cm.tool_arm, cm.has_tool, cm.geom_group, cm.arm_qpos,
                          cm.arm_dof, cm.finger_qpos, cm._pairs, cm._arrays, dict(cm.margins))


def _build(
    tool: str | None, tool_arm: str, action_point: Pose, options: object, tool_spec: object
) -> CollisionModel:
    from tooluse.sim.robot import NEUTRAL_Q
    from tooluse.sim.scene import TOOL_PREFIX, _add_environment, _classify_bodies

    spec = build_robot_spec()
    _add_environment(spec, action_point, options)  # type: ignore[arg-type]
    if tool is not None:
        from tooluse.sim import tools

        ts = tool_spec if tool_spec is not None else tools.tool_spec(tool, tool_arm)
        tools.add_tool(spec, spec.body(GRIP_BODY[tool_arm]),
                       ts if isinstance(ts, tools.ToolSpec) else tool,
                       ts.grip_from_tool, prefix=TOOL_PREFIX,  # type: ignore[attr-defined]
                       freejoint=False)
    _strip_visuals(spec)
    try:
        model = spec.compile()
    except ValueError as exc:
        raise SimulationError(f"the collision model for tool {tool!r} does not compile: {exc}") \
            from exc
    data = mujoco.MjData(model)
    body_group = _classify_bodies(model)
    geom_group = tuple(
        body_group[int(model.geom_bodyid[g])]
        if (model.geom_contype[g] or model.geom_conaffinity[g]) else None
        for g in range(model.ngeom)
    )

    def qadr(joint: str) -> int:
        return int(model.joint(joint).qposadr[0])

    arm_qpos = {a: np.array([qadr(j) for j in ARM_JOINTS[a]]) for a in ARMS}
    arm_dof = {a: np.array([int(model.joint(j).dofadr[0]) for j in ARM_JOINTS[a]]) for a in ARMS}
    finger_qpos = {a: np.array([qadr(j) for j in FINGER_JOINTS[a]]) for a in ARMS}
    cm = CollisionModel(model, data, tool_arm, tool is not None, geom_group, arm_qpos, arm_dof,
                        finger_qpos)
    from tooluse.sim.robot import finger_positions

    for arm in ARMS:
        data.qpos[arm_qpos[arm]] = NEUTRAL_Q[arm]
        data.qpos[finger_qpos[arm]] = finger_positions(
            0.0 if (tool is not None and arm == tool_arm) else 1.0
        )
    mujoco.mj_kinematics(model, data)
    return cm


__all__ = [
    "ARM_MARGIN",
    "BODY_MARGIN",
    "DETECTION_DISTANCE",
    "FINGER_TOOL_MARGIN",
    "INTERACTION_PHASES",
    "MARGINS",
    "PAIR_CLASSES",
    "TABLE_MARGIN",
    "TOOL_MARGIN",
    "TOOL_TABLE_MARGIN",
    "Clearance",
    "CollisionModel",
    "PairArrays",
    "PairSet",
    "build_collision_model",
    "tool_radius",
]
