"""Collision-free joint-space paths for one arm: the executor's transits.

When a Cartesian motion step of a plan cannot be tracked (its path leaves the arm's
workspace, or runs a joint onto its limit on the way), the executor may replace the middle
of that step by a joint-space *transit* (:func:`tooluse.sim.executor.transit_radii`). A
straight line in joint space often sweeps a link through the held tool; this module finds
a path that keeps every clearance margin of the collision model
(:mod:`tooluse.sim.collision`), with the other arm and the grippers where they are.

The planner is a bidirectional rapidly-exploring random tree (RRT-Connect; Kuffner and
LaValle, ICRA 2000) in the arm's 7 joint angles, followed by random shortcutting. A
configuration is valid when no pair of the arm's ``"free"`` pair sets is closer than its
margin (or than the start already is, for a class that starts inside its margin; the goal
keeps every margin); an edge is valid when its configurations every :data:`RESOLUTION` rad are. The
random draws come from a generator seeded by the caller, so a plan's transit is the same
every time.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from tooluse._schema import check_arm, other_arm
from tooluse.frames import FloatArray
from tooluse.sim.collision import CollisionModel

#: rad, the largest joint step of one tree extension.
STEP = 0.3
#: rad, edges are checked every this much (largest joint change between two checks).
RESOLUTION = 0.05
#: Tree extensions before the planner gives up.
MAX_ITERATIONS = 1500
#: Shortcut attempts on a found path.
SHORTCUTS = 60
#: rad kept from the joint limits by sampled configurations.
LIMIT_MARGIN = 0.02


class JointPathPlanner:
    """RRT-Connect for one arm in a :class:`~tooluse.sim.collision.CollisionModel`.

    ``q_other`` poses the other arm and ``openings`` the grippers (0 closed .. 1 open);
    both stay fixed while this arm moves. ``phase``: the interaction phase whose margins
    are kept (``"free"``, or ``"approach"`` for a transit that ends next to the button).
    """

    def __init__(
        self,
        collision: CollisionModel,
        arm: str,
        q_other: FloatArray,
        openings: Mapping[str, float] | None = None,
        phase: str = "free",
    ) -> None:
        self.collision = collision
        self.arm = check_arm("arm", arm)
        #: the interaction phase whose pair sets and margins every configuration keeps
        #: (:meth:`~tooluse.sim.collision.CollisionModel.pair_sets`)
        self.phase = phase
        self._other = {other_arm(arm): np.asarray(q_other, dtype=np.float64)}
        self._openings = dict(openings) if openings is not None else None
        model = collision.model
        ids = collision.arm_dof[arm]
        jnt = [int(model.dof_jntid[d]) for d in ids]
        rng = model.jnt_range[jnt]
        self.lower = rng[:, 0] + LIMIT_MARGIN
        self.upper = rng[:, 1] - LIMIT_MARGIN
        self._floor: dict[str, float] = {}
        self.checks = 0  #: validity checks made (for tests and benchmarks)

    # ---------------------------------------------------------------- validity
    def clearance_by_class(self, q: FloatArray) -> dict[str, tuple[float, float]]:
        """pair class -> (distance, margin) of the closest pair in configuration ``q``."""
        cm = self.collision
        cm.set_state({self.arm: q, **self._other}, self._openings)
        return {c.pair_class: (c.distance, c.margin)
                for c in cm.clearances(self.arm, self.phase)}

    def valid(self, q: FloatArray) -> bool:
        """Within the joint limits and every class at least at its margin (or its floor)."""
        return self._valid(q, self._floor)

    def valid_goal(self, q: FloatArray) -> bool:
        """Within the joint limits and every class at least at its margin."""
        return self._valid(np.asarray(q, dtype=np.float64), {})

    def _valid(self, q: FloatArray, floor: Mapping[str, float]) -> bool:
        self.checks += 1
        if np.any(q < self.lower - LIMIT_MARGIN) or np.any(q > self.upper + LIMIT_MARGIN):
            return False
        for cls, (dist, margin) in self.clearance_by_class(q).items():
            if dist < min(margin, floor.get(cls, margin)):
                return False
        return True

    def edge_valid(self, a: FloatArray, b: FloatArray) -> bool:
        """Every configuration on the straight line a -> b, every :data:`RESOLUTION` rad."""
        n = int(np.ceil(float(np.max(np.abs(b - a))) / RESOLUTION))
        for i in range(1, n + 1):
            if not self.valid(a + (b - a) * (i / n)):
                return False
        return True

    # ---------------------------------------------------------------- planning
    def plan(self, q_start: FloatArray, q_goal: FloatArray,
             rng: np.random.Generator) -> FloatArray | None:
        """Waypoints (m, 7) from ``q_start`` to ``q_goal`` keeping the margins, or None.

        The straight line is tried first; otherwise RRT-Connect and shortcutting.
        """
        start = np.asarray(q_start, dtype=np.float64)
        goal = np.asarray(q_goal, dtype=np.float64)
        # a class that starts inside its margin may stay as close as it is there; the
        # goal must keep every margin
        self._floor = {cls: dist - 1e-6 for cls, (dist, _m) in
                       self.clearance_by_class(start).items()}
        if not self.valid_goal(goal):
            return None
        if self.edge_valid(start, goal):
            return np.stack([start, goal])
        path = self._rrt_connect(start, goal, rng)
        if path is None:
            return None
        return self._shortcut(path, rng)

    def _extend(self, nodes: list[FloatArray], parents: list[int],
                target: FloatArray) -> int | None:
        arr = np.asarray(nodes)
        i = int(np.argmin(np.sum((arr - target) ** 2, axis=1)))
        near = nodes[i]
        delta = target - near
        size = float(np.max(np.abs(delta)))
        new = target if size <= STEP else near + delta * (STEP / size)
        if not self.edge_valid(near, new):
            return None
        nodes.append(new)
        parents.append(i)
        return len(nodes) - 1

    def _rrt_connect(self, start: FloatArray, goal: FloatArray,
                     rng: np.random.Generator) -> list[FloatArray] | None:
        trees = [([start], [-1]), ([goal], [-1])]
        for it in range(MAX_ITERATIONS):
            a, b = trees[it % 2], trees[(it + 1) % 2]
            sample = rng.uniform(self.lower, self.upper)
            k = self._extend(a[0], a[1], sample)
            if k is None:
                continue
            target = a[0][k]
            # connect: grow the other tree towards the new node until blocked or there
            while True:
                j = self._extend(b[0], b[1], target)
                if j is None:
                    break
                if np.max(np.abs(b[0][j] - target)) < 1e-12:
                    half_a = _branch(a, k)
                    half_b = _branch(b, j)
                    path = half_a[::-1] + half_b[1:]
                    return path if it % 2 == 0 else path[::-1]
        return None

    def _shortcut(self, path: list[FloatArray], rng: np.random.Generator) -> FloatArray:
        pts = list(path)
        for _ in range(SHORTCUTS):
            if len(pts) <= 2:
                break
            i, j = sorted(rng.choice(len(pts), size=2, replace=False).tolist())
            if j - i < 2:
                continue
            if self.edge_valid(pts[i], pts[j]):
                pts = pts[: i + 1] + pts[j:]
        return np.stack(pts)


def _branch(tree: tuple[list[FloatArray], list[int]], k: int) -> list[FloatArray]:
    nodes, parents = tree
    out = []
    while k >= 0:
        out.append(nodes[k])
        k = parents[k]
    return out


def path_lengths(path: FloatArray) -> FloatArray:
    """Cumulative Euclidean joint-space length at each waypoint (starts at 0)."""
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(seg)])


def path_at(path: FloatArray, lengths: FloatArray, s: float) -> FloatArray:
    """The point of ``path`` at fraction ``s`` (0..1) of its length."""
    total = float(lengths[-1])
    if s >= 1.0:
        return np.asarray(path[-1]).copy()
    if s <= 0.0 or total <= 0.0 or len(path) == 1:
        return np.asarray(path[0]).copy()
    x = s * total
    i = int(np.searchsorted(lengths, x, side="right")) - 1
    i = min(max(i, 0), len(path) - 2)
    span = lengths[i + 1] - lengths[i]
    w = 0.0 if span <= 0 else (x - lengths[i]) / span
    return path[i] + w * (path[i + 1] - path[i])


def peak_joint_speed(path: FloatArray, duration: float) -> FloatArray:
    """Largest speed (rad/s) of each joint when ``path`` is run by a minimum-jerk profile
    along its length in ``duration`` seconds (peak path speed 1.875 x mean)."""
    lengths = path_lengths(path)
    total = float(lengths[-1])
    if total <= 0.0:
        return np.zeros(path.shape[1])
    seg = np.diff(path, axis=0)
    seg_len = np.diff(lengths)
    ok = seg_len > 0
    share = np.max(np.abs(seg[ok]) / seg_len[ok, None], axis=0)
    return 1.875 * total / max(duration, 1e-9) * share


__all__ = [
    "LIMIT_MARGIN",
    "MAX_ITERATIONS",
    "RESOLUTION",
    "SHORTCUTS",
    "STEP",
    "JointPathPlanner",
    "path_at",
    "path_lengths",
    "peak_joint_speed",
]
