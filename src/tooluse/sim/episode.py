"""Episode: what the simulated robot did while executing a plan (100 Hz control time base).

Everything is in the base frame, quaternions xyzw. ``button_travel`` is the button's slide
travel (m, 0 at rest, positive pushed in); ``tool_slip`` is the distance (m) of the tool
body from where the holding gripper's weld keeps it (grip pose @ grip_from_tool).

Collisions are contact *events* between bodies of different groups: one
:class:`Collision` per pair of bodies from the first control tick they touch
(penetration >= 0) until they separate, with the deepest penetration seen. The expected
contacts are recorded too (the holding fingers on the tool from t = 0, the button arm's
gripper on the button); the monitor decides which contacts count as a failure.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tooluse._parquet import float_column, read_columns, write_columns
from tooluse._schema import ARMS
from tooluse.errors import FileFormatError
from tooluse.frames import FloatArray, Pose

EPISODE_SCHEMA_VERSION = 1


@dataclass(frozen=True)
class Collision:
    """A contact event between two bodies of different groups."""

    time: float  #: s, first control tick of the contact
    body_a: str
    body_b: str
    group_a: str
    group_b: str
    #: m, deepest geometric penetration during the event (>= 0); 0 for a contact the
    #: solver acts on while the surfaces are still inside the geoms' margin (arm links and
    #: head: 1 mm each), which already pushes the bodies apart
    depth: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "time": self.time,
            "body_a": self.body_a,
            "body_b": self.body_b,
            "group_a": self.group_a,
            "group_b": self.group_b,
            "depth": self.depth,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Collision:
        return cls(**dict(data))

    @property
    def groups(self) -> frozenset[str]:
        return frozenset((self.group_a, self.group_b))


@dataclass
class Episode:
    """The executed trajectory of one plan on the simulated Baxter."""

    times: FloatArray  #: (T,) s from the start of execution
    ee_positions: dict[str, FloatArray]  #: arm -> (T, 3) grip-site position
    ee_quaternions: dict[str, FloatArray]  #: arm -> (T, 4) xyzw
    joint_positions: dict[str, FloatArray]  #: arm -> (T, 7) rad, s0..w2
    gripper_opening: dict[str, FloatArray]  #: arm -> (T,) measured, 0 closed .. 1 open
    gripper_command: dict[str, FloatArray]  #: arm -> (T,) commanded, 0 .. 1
    button_travel: FloatArray  #: (T,) m
    tip_positions: FloatArray  #: (T, 3) tool tip site
    tip_quaternions: FloatArray  #: (T, 4)
    tool_slip: FloatArray  #: (T,) m
    collisions: list[Collision]
    step_index: np.ndarray  #: (T,) int, index into plan.steps, -1 between steps
    action_point: Pose
    neutral: dict[str, Pose]
    tool: str
    tool_arm: str
    timed_out: bool
    plan_method: str
    #: commanded grip-site targets (what the controller was asked to track)
    target_positions: dict[str, FloatArray] = field(default_factory=dict)
    target_quaternions: dict[str, FloatArray] = field(default_factory=dict)
    metadata: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.times)

    @property
    def duration(self) -> float:
        return float(self.times[-1] - self.times[0]) if len(self.times) else 0.0

    @property
    def button_arm(self) -> str:
        return ARMS[1] if self.tool_arm == ARMS[0] else ARMS[0]

    def ee_pose(self, arm: str, index: int) -> Pose:
        return Pose(self.ee_positions[arm][index], self.ee_quaternions[arm][index])

    def tip_pose(self, index: int) -> Pose:
        return Pose(self.tip_positions[index], self.tip_quaternions[index])

    # ------------------------------------------------------------ comparison
    def equals(self, other: Episode) -> bool:
        """Bit-for-bit equality of every signal and field (for determinism checks)."""
        if not isinstance(other, Episode):
            return False
        a, b = self.to_columns(), other.to_columns()
        if a.keys() != b.keys():
            return False
        if any(not np.array_equal(a[k], b[k]) for k in a):
            return False
        return self._header() == other._header()

    # ------------------------------------------------------------ files
    def to_columns(self) -> dict[str, np.ndarray]:
        cols: dict[str, np.ndarray] = {"time": self.times}
        for arm in ARMS:
            for k, c in enumerate("xyz"):
                cols[f"{arm}_{c}"] = self.ee_positions[arm][:, k]
            for k, c in enumerate(("qx", "qy", "qz", "qw")):
                cols[f"{arm}_{c}"] = self.ee_quaternions[arm][:, k]
            for k in range(7):
                cols[f"{arm}_joint{k}"] = self.joint_positions[arm][:, k]
            cols[f"{arm}_gripper_opening"] = self.gripper_opening[arm]
            cols[f"{arm}_gripper_command"] = self.gripper_command[arm]
            if arm in self.target_positions:
                for k, c in enumerate("xyz"):
                    cols[f"{arm}_target_{c}"] = self.target_positions[arm][:, k]
                for k, c in enumerate(("qx", "qy", "qz", "qw")):
                    cols[f"{arm}_target_{c}"] = self.target_quaternions[arm][:, k]
        cols["button_travel"] = self.button_travel
        for k, c in enumerate("xyz"):
            cols[f"tip_{c}"] = self.tip_positions[:, k]
        for k, c in enumerate(("qx", "qy", "qz", "qw")):
            cols[f"tip_{c}"] = self.tip_quaternions[:, k]
        cols["tool_slip"] = self.tool_slip
        cols["step_index"] = np.asarray(self.step_index, dtype=np.int64)
        return cols

    def _header(self) -> dict[str, Any]:
        return {
            "kind": "episode",
            "schema_version": EPISODE_SCHEMA_VERSION,
            "tool": self.tool,
            "tool_arm": self.tool_arm,
            "plan_method": self.plan_method,
            "timed_out": bool(self.timed_out),
            "action_point": self.action_point.to_dict(),
            "neutral": {arm: p.to_dict() for arm, p in self.neutral.items()},
            "collisions": [c.to_dict() for c in self.collisions],
            "metadata": dict(self.metadata),
        }

    def to_parquet(self, path: str | os.PathLike[str]) -> Path:
        return write_columns(path, self.to_columns(), self._header())

    @classmethod
    def from_parquet(cls, path: str | os.PathLike[str]) -> Episode:
        """Read an episode file; a file that is not one, or whose columns or header are
        not what an episode holds, is a :class:`FileFormatError` naming what is wrong."""
        from tooluse._fields import Fields
        from tooluse._paths import input_path

        p = input_path(path, "episode file")
        header, table = read_columns(
            p, "episode", EPISODE_SCHEMA_VERSION,
            required=("tool", "tool_arm", "plan_method", "timed_out", "action_point",
                      "neutral", "collisions"))
        f = Fields(repr(str(p)), "write the episode again (tooluse sim run --episode)")
        neutral_raw = f.mapping("neutral", header["neutral"])
        collisions = [
            _collision(f, f"collisions[{i}]", c)
            for i, c in enumerate(f.sequence("collisions", header["collisions"],
                                             max_len=MAX_COLLISIONS))]
        timed_out = header["timed_out"]
        if not isinstance(timed_out, bool):
            f.fail("timed_out", f"must be true or false, got {timed_out!r}")
        fields: dict[str, Any] = {
            "tool": f.tool("tool", header["tool"]),
            "tool_arm": f.string("tool_arm", header["tool_arm"], ARMS),
            "plan_method": f.string("plan_method", header["plan_method"]),
            "timed_out": timed_out,
            "action_point": f.pose("action_point", header["action_point"]),
            "neutral": {a: f.pose(f"neutral.{a}", f.get("neutral", neutral_raw, a))
                        for a in ARMS},
            "collisions": collisions,
            "metadata": dict(f.mapping("metadata", header.get("metadata", {}))),
        }
        names = set(table)

        def col(name: str) -> FloatArray:
            if name not in names:
                raise FileFormatError(f"{str(p)!r} lacks episode column {name!r}; write the "
                                      "episode again")
            return float_column(p, "episode", name, table[name], finite=True)

        def stack(names_: list[str], unit: bool = False) -> FloatArray:
            values = np.column_stack([col(n) for n in names_])
            # a component beyond 1.5 is no unit quaternion (and would overflow the norm)
            off = (np.any(np.abs(values) > 1.5, axis=1)
                   | (np.abs(np.linalg.norm(np.clip(values, -1.5, 1.5), axis=1) - 1.0) > 1e-3))
            if unit and np.any(off):
                k = int(np.argmax(off))
                raise FileFormatError(f"{str(p)!r}: {names_[0][:-2]}q* at row {k} is not a "
                                      "unit quaternion; write the episode again")
            return values

        q_names = ("qx", "qy", "qz", "qw")
        times = col("time")
        if len(times) < 1 or np.any(np.diff(times) <= 0):
            raise FileFormatError(f"{str(p)!r}: the time column must hold at least one sample "
                                  "and increase strictly; write the episode again")
        targets_p = {}
        targets_q = {}
        for arm in ARMS:
            if f"{arm}_target_x" in names:
                targets_p[arm] = stack([f"{arm}_target_{c}" for c in "xyz"])
                targets_q[arm] = stack([f"{arm}_target_{c}" for c in q_names], unit=True)
        step_index = col("step_index")
        if (np.any(step_index != np.round(step_index)) or np.any(step_index < -1)
                or np.any(step_index > MAX_STEP_INDEX)):
            raise FileFormatError(f"{str(p)!r}: step_index must hold whole numbers in [-1, "
                                  f"{MAX_STEP_INDEX}]; write the episode again")
        return cls(
            times=times,
            ee_positions={a: stack([f"{a}_{c}" for c in "xyz"]) for a in ARMS},
            ee_quaternions={a: stack([f"{a}_{c}" for c in q_names], unit=True) for a in ARMS},
            joint_positions={a: stack([f"{a}_joint{k}" for k in range(7)]) for a in ARMS},
            gripper_opening={a: col(f"{a}_gripper_opening") for a in ARMS},
            gripper_command={a: col(f"{a}_gripper_command") for a in ARMS},
            button_travel=col("button_travel"),
            tip_positions=stack([f"tip_{c}" for c in "xyz"]),
            tip_quaternions=stack([f"tip_{c}" for c in q_names], unit=True),
            tool_slip=col("tool_slip"),
            step_index=step_index.astype(np.int64),
            target_positions=targets_p,
            target_quaternions=targets_q,
            **fields,
        )


#: Collision events an episode file may list.
MAX_COLLISIONS = 100_000
#: The largest plan step index an episode file may hold (plans have at most 10,000 steps).
MAX_STEP_INDEX = 1_000_000


def _collision(f: Any, path: str, value: object) -> Collision:
    d = f.mapping(path, value)
    extra = sorted(set(d) - set(Collision.__dataclass_fields__))
    if extra:
        f.fail(f"{path}.{extra[0]}", "is not a field of a collision")
    return Collision(
        time=f.number(f"{path}.time", f.get(path, d, "time")),
        body_a=f.string(f"{path}.body_a", f.get(path, d, "body_a")),
        body_b=f.string(f"{path}.body_b", f.get(path, d, "body_b")),
        group_a=f.string(f"{path}.group_a", f.get(path, d, "group_a")),
        group_b=f.string(f"{path}.group_b", f.get(path, d, "group_b")),
        depth=f.number(f"{path}.depth", f.get(path, d, "depth"), low=0.0),
    )


__all__ = ["EPISODE_SCHEMA_VERSION", "Collision", "Episode"]
