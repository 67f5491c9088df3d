"""Demonstration: what the robot records during one kinesthetic demonstration.

A :class:`Demonstration` holds, on one time base (seconds from the start of the
recording), for each arm (``left``, ``right``): the end-effector pose in Baxter's
``base`` frame, the measured gripper opening (0 closed .. 1 open), the commanded
gripper opening, and the arm's activation S_i (the cuff-button toggle); and the pose of
the action point P (per sample; a static pose is broadcast). It is validated at
construction, so everything downstream can trust it.

Files: Parquet is the native format (one row per sample, metadata as JSON in the
file's key-value metadata under ``tooluse``); CSV with the same column names is read
for hand-made data. See ``docs/formats.md``.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tooluse._atomic import atomic_path
from tooluse._parquet import read_columns, write_columns
from tooluse._paths import input_path
from tooluse._schema import ARMS, check_arm, check_tool, other_arm
from tooluse._validate import seen
from tooluse.errors import DemonstrationError, FileFormatError
from tooluse.frames import QUATERNION_NORM_TOLERANCE, FloatArray, Pose

DEMO_SCHEMA_VERSION = 1
#: Positions beyond this (m) from the robot base are taken for millimetres.
MAX_PLAUSIBLE_POSITION = 10.0
_POSE_COLS = ("x", "y", "z", "qx", "qy", "qz", "qw")


def _finite(field_name: str, arr: NDArray[Any]) -> None:
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise DemonstrationError(
            f"{field_name} is {float(arr[tuple(bad)])} at sample {int(bad[0])}; "
            "drop or interpolate that sample before building the Demonstration"
        )


def _numbers(field_name: str, values: object) -> NDArray[Any]:
    """``values`` as a numeric (or boolean) numpy array, else a DemonstrationError."""
    if isinstance(values, str | bytes | Mapping):
        raise DemonstrationError(f"{field_name} must be an array of numbers, got {seen(values)}")
    try:
        raw = np.asarray(values)
    except (ValueError, TypeError) as exc:  # ragged nesting
        raise DemonstrationError(
            f"{field_name} must be a rectangular array of numbers, got {seen(values)}"
        ) from exc
    if raw.dtype.kind not in "iufb":
        raise DemonstrationError(
            f"{field_name} must hold numbers, got {seen(values)} (dtype {raw.dtype})"
        )
    return raw


def _array(field_name: str, values: ArrayLike, n: int, width: int | None) -> FloatArray:
    arr = np.asarray(_numbers(field_name, values), dtype=np.float64)
    want = (n,) if width is None else (n, width)
    if width is not None and arr.shape == (width,):
        arr = np.broadcast_to(arr, want).copy()
    if arr.shape != want:
        raise DemonstrationError(
            f"{field_name} must have shape {want} to match {n} timestamps, got {arr.shape}"
        )
    _finite(field_name, arr)
    return arr


def _positions(field_name: str, values: ArrayLike, n: int) -> FloatArray:
    p = _array(field_name, values, n, 3)
    far = np.abs(p) > MAX_PLAUSIBLE_POSITION
    if np.any(far):
        i, j = (int(k) for k in np.argwhere(far)[0])
        raise DemonstrationError(
            f"{field_name} is {p[i, j]:.6g} at sample {i}: more than "
            f"{MAX_PLAUSIBLE_POSITION:g} m from the robot, which looks like millimetres; "
            "convert positions to metres"
        )
    return p


def _quaternions(field_name: str, values: ArrayLike, n: int) -> FloatArray:
    q = _array(field_name, values, n, 4)
    with np.errstate(over="ignore", invalid="ignore"):  # huge values: refused below
        norms = np.linalg.norm(q, axis=1)
    bad = np.abs(norms - 1.0) > QUATERNION_NORM_TOLERANCE
    if np.any(bad):
        i = int(np.argmax(bad))
        raise DemonstrationError(
            f"{field_name} at sample {i} has norm {norms[i]:.6g}, not a unit quaternion; "
            "pass unit quaternions in [x, y, z, w] order"
        )
    return unit_rows(q, norms)


def unit_rows(q: FloatArray, norms: FloatArray | None = None) -> FloatArray:
    """Rows of ``q`` scaled to unit norm; rows already unit to 1e-12 are kept bit for bit,
    so writing and reading a file gives back exactly the same numbers."""
    n = np.linalg.norm(q, axis=-1) if norms is None else norms
    scale = np.where(np.abs(n - 1.0) > 1e-12, n, 1.0)
    return np.asarray(q / scale[..., None])


@dataclass(frozen=True)
class ArmRecording:
    """One arm's recorded signals, all sampled on the demonstration's time base."""

    positions: FloatArray  #: (N, 3) end-effector position in the base frame, m
    quaternions: FloatArray  #: (N, 4) end-effector orientation, xyzw
    gripper: FloatArray  #: (N,) measured opening, 0 closed .. 1 open
    gripper_command: FloatArray  #: (N,) commanded opening, 0 closed .. 1 open
    activation: NDArray[np.bool_]  #: (N,) S_i: True while this arm is being recorded

    @property
    def poses(self) -> tuple[FloatArray, FloatArray]:
        return self.positions, self.quaternions

    def pose(self, index: int) -> Pose:
        return Pose(self.positions[index], self.quaternions[index])

    def _checked(self, arm: str, n: int) -> ArmRecording:
        gripper = _array(f"{arm}.gripper", self.gripper, n, None)
        command = _array(f"{arm}.gripper_command", self.gripper_command, n, None)
        for name, g in ((f"{arm}.gripper", gripper), (f"{arm}.gripper_command", command)):
            out = (g < -1e-6) | (g > 1.0 + 1e-6)
            if np.any(out):
                i = int(np.argmax(out))
                hint = " (Baxter reports 0..100: divide by 100)" if g.max() > 1.5 else ""
                raise DemonstrationError(
                    f"{name} is {g[i]:.6g} at sample {i}; gripper openings run from "
                    f"0 (closed) to 1 (open){hint}"
                )
        act = _numbers(f"{arm}.activation", self.activation)
        if act.shape != (n,):
            raise DemonstrationError(
                f"{arm}.activation must have shape ({n},) to match the timestamps, got {act.shape}"
            )
        if act.dtype != np.bool_:
            act_f = np.asarray(act, dtype=np.float64)
            _finite(f"{arm}.activation", act_f)
            act = act_f > 0.5
        return ArmRecording(
            positions=_positions(f"{arm}.positions", self.positions, n),
            quaternions=_quaternions(f"{arm}.quaternions", self.quaternions, n),
            gripper=np.clip(gripper, 0.0, 1.0),
            gripper_command=np.clip(command, 0.0, 1.0),
            activation=act.astype(bool),
        )


@dataclass(frozen=True)
class Demonstration:
    """One dual-arm kinesthetic demonstration of a tool use (validated at construction).

    ``action_point_positions``/``action_point_quaternions`` may be given as one pose
    ``(3,)``/``(4,)`` for a static action point; they are stored per sample.
    """

    times: FloatArray
    arms: Mapping[str, ArmRecording]
    action_point_positions: FloatArray
    action_point_quaternions: FloatArray
    tool: str
    tool_arm: str
    source: str = ""
    joint_names: tuple[str, ...] = ()
    joint_positions: FloatArray | None = None  #: (N, J) when the recording has joint states
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        times = np.asarray(_numbers("times", self.times), dtype=np.float64)
        if times.ndim != 1:
            raise DemonstrationError(f"times must be one-dimensional (N,), got shape {times.shape}")
        n = len(times)
        if n < 2:
            raise DemonstrationError(f"a demonstration needs at least 2 samples, got {n}")
        _finite("times", times)
        steps = np.diff(times)
        if np.any(steps <= 0):
            i = int(np.argmax(steps <= 0)) + 1
            what = "duplicates" if steps[i - 1] == 0 else "goes back from"
            raise DemonstrationError(
                f"times {what} the previous timestamp at sample {i} ({times[i]!r} after "
                f"{times[i - 1]!r}); sort the samples and drop duplicates"
            )
        check_tool("tool", self.tool, DemonstrationError)
        try:
            check_arm("tool_arm", self.tool_arm)
        except Exception as exc:
            raise DemonstrationError(str(exc)) from exc
        if not isinstance(self.arms, Mapping):
            raise DemonstrationError(
                f"arms must be a mapping {{'left': ArmRecording, 'right': ArmRecording}}, got "
                f"{seen(self.arms)}"
            )
        missing = [a for a in ARMS if a not in self.arms]
        if missing:
            raise DemonstrationError(
                f"arms is missing {missing}; a demonstration records both arms {list(ARMS)}"
            )
        for a in ARMS:
            if not isinstance(self.arms[a], ArmRecording):
                raise DemonstrationError(
                    f"arms[{a!r}] must be an ArmRecording, got {type(self.arms[a]).__name__}"
                )
        if not isinstance(self.metadata, Mapping):
            raise DemonstrationError(f"metadata must be a mapping, got {seen(self.metadata)}")
        if not isinstance(self.source, str):
            raise DemonstrationError(f"source must be a string, got {seen(self.source)}")
        if isinstance(self.joint_names, str | bytes | Mapping) or not isinstance(
            self.joint_names, Sequence
        ) or not all(isinstance(j, str) for j in self.joint_names):
            raise DemonstrationError(
                f"joint_names must be a sequence of strings, got {seen(self.joint_names)}"
            )
        arms = {a: self.arms[a]._checked(a, n) for a in ARMS}
        if self.action_point_positions is None or self.action_point_quaternions is None:
            raise DemonstrationError(
                "the action point is missing; pass action_point_positions and "
                "action_point_quaternions (one static pose or one per sample)"
            )
        ap_p = _positions("action_point_positions", self.action_point_positions, n)
        ap_q = _quaternions("action_point_quaternions", self.action_point_quaternions, n)
        if not any(r.activation.any() for r in arms.values()):
            raise DemonstrationError(
                "no arm is ever activated (S1 and S2 are off throughout); toggle the cuff "
                "button around each motion, or check which button maps to activation"
            )
        joints = None
        if self.joint_positions is not None:
            joints = np.asarray(_numbers("joint_positions", self.joint_positions),
                                dtype=np.float64)
            if joints.shape != (n, len(self.joint_names)):
                raise DemonstrationError(
                    f"joint_positions must have shape ({n}, {len(self.joint_names)}) for "
                    f"joint_names {list(self.joint_names)}, got {joints.shape}"
                )
            _finite("joint_positions", joints)
        for arr in (times, ap_p, ap_q):
            arr.setflags(write=False)
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "arms", arms)
        object.__setattr__(self, "action_point_positions", ap_p)
        object.__setattr__(self, "action_point_quaternions", ap_q)
        object.__setattr__(self, "joint_positions", joints)
        object.__setattr__(self, "joint_names", tuple(self.joint_names))
        object.__setattr__(self, "metadata", dict(self.metadata))

    # ------------------------------------------------------------------ views
    @property
    def n_samples(self) -> int:
        return len(self.times)

    @property
    def duration(self) -> float:
        return float(self.times[-1] - self.times[0])

    @property
    def button_arm(self) -> str:
        """The arm that operates the tool (the one not holding it)."""
        return other_arm(self.tool_arm)

    def action_point(self, index: int | None = None) -> Pose:
        """P at sample ``index``; by default the median over the recording (robust to jitter)."""
        if index is not None:
            return Pose(self.action_point_positions[index], self.action_point_quaternions[index])
        pos = np.median(self.action_point_positions, axis=0)
        from scipy.spatial.transform import Rotation

        quat = Rotation.from_quat(self.action_point_quaternions.copy()).mean().as_quat()
        return Pose(pos, quat)

    def with_metadata(self, **items: Any) -> Demonstration:
        return replace(self, metadata={**self.metadata, **items})

    # ------------------------------------------------------------------ columns
    def to_columns(self) -> dict[str, NDArray[Any]]:
        """One flat column per signal (the Parquet/CSV layout)."""
        cols: dict[str, NDArray[Any]] = {"time": self.times}
        for arm in ARMS:
            rec = self.arms[arm]
            pose = np.hstack([rec.positions, rec.quaternions])
            for k, name in enumerate(_POSE_COLS):
                cols[f"{arm}_{name}"] = pose[:, k]
            cols[f"{arm}_gripper"] = rec.gripper
            cols[f"{arm}_gripper_command"] = rec.gripper_command
            cols[f"{arm}_active"] = rec.activation
        ap = np.hstack([self.action_point_positions, self.action_point_quaternions])
        for k, name in enumerate(_POSE_COLS):
            cols[f"action_{name}"] = ap[:, k]
        if self.joint_positions is not None:
            for k, name in enumerate(self.joint_names):
                cols[f"joint_{name}"] = self.joint_positions[:, k]
        return cols

    def _header(self) -> dict[str, Any]:
        return {
            "kind": "demonstration",
            "schema_version": DEMO_SCHEMA_VERSION,
            "tool": self.tool,
            "tool_arm": self.tool_arm,
            "source": self.source,
            "units": {"position": "m", "time": "s", "quaternion": "xyzw", "gripper": "0..1"},
            "metadata": dict(self.metadata),
        }

    @classmethod
    def from_columns(
        cls,
        cols: Mapping[str, ArrayLike],
        *,
        tool: str,
        tool_arm: str,
        source: str = "",
        metadata: Mapping[str, Any] | None = None,
        action_point: Pose | None = None,
    ) -> Demonstration:
        """Build from flat columns; ``action_point`` stands in for missing ``action_*`` columns.

        Each column must be one-dimensional and numeric (``*_active`` may also be boolean;
        ``time`` may be an Arrow/numpy timestamp or duration, read as seconds from the first
        sample); anything else raises :class:`FileFormatError` naming the column and the
        type found.
        """
        if not isinstance(cols, Mapping):
            raise FileFormatError(
                f"columns must be a mapping of column name to values, got {type(cols).__name__}"
            )
        if "time" not in cols:
            raise FileFormatError(
                f"column 'time' is missing (found {sorted(map(str, cols))[:40]}); see "
                "docs/formats.md for the column names"
            )
        times = _time_column(cols["time"])
        n = len(times)

        def col(name: str, kind: str = "number") -> NDArray[Any]:
            if name not in cols:
                raise FileFormatError(
                    f"column {name!r} is missing (found {sorted(map(str, cols))[:40]}); see "
                    "docs/formats.md for the column names"
                )
            return _column(name, cols[name], n, kind)

        arms = {}
        for arm in ARMS:
            pose = np.stack([col(f"{arm}_{c}") for c in _POSE_COLS], axis=1)
            gripper = col(f"{arm}_gripper")
            command = (
                col(f"{arm}_gripper_command")
                if f"{arm}_gripper_command" in cols
                else gripper.copy()
            )
            active = col(f"{arm}_active", "activation")
            if active.dtype != np.bool_:
                _finite(f"column {arm}_active", active)
                active = active > 0.5
            arms[arm] = ArmRecording(pose[:, :3], pose[:, 3:], gripper, command, active)
        if "action_x" in cols:
            ap = np.stack([col(f"action_{c}") for c in _POSE_COLS], axis=1)
            ap_p, ap_q = ap[:, :3], ap[:, 3:]
        elif action_point is not None:
            ap_p, ap_q = action_point.position, action_point.quaternion
        else:
            raise DemonstrationError(
                "the action point is missing: the file has no action_x..action_qw columns; "
                "add them or pass action_point=Pose(...)"
            )
        joint_names = tuple(
            c[len("joint_"):] for c in cols if isinstance(c, str) and c.startswith("joint_")
        )
        joints = np.stack([col(f"joint_{j}") for j in joint_names], 1) if joint_names else None
        if metadata is not None and not isinstance(metadata, Mapping):
            raise FileFormatError(
                f"metadata must be a mapping (a JSON object), got {type(metadata).__name__} "
                f"{seen(metadata)}"
            )
        if not isinstance(source, str):
            raise FileFormatError(f"source must be a string, got {seen(source)}")
        return cls(
            times=times,
            arms=arms,
            action_point_positions=ap_p,
            action_point_quaternions=ap_q,
            tool=tool,
            tool_arm=tool_arm,
            source=source,
            joint_names=joint_names,
            joint_positions=joints,
            metadata=dict(metadata or {}),
        )

    # ------------------------------------------------------------------ files
    def to_parquet(self, path: str | os.PathLike[str]) -> Path:
        """Write the demonstration to ``path`` (atomically) and return the path."""
        return write_columns(path, self.to_columns(), self._header())

    @classmethod
    def from_parquet(cls, path: str | os.PathLike[str]) -> Demonstration:
        p = input_path(path, "demonstration file")
        header, cols = read_columns(
            p, "demonstration", DEMO_SCHEMA_VERSION, required=("tool", "tool_arm"),
            not_ours_hint="hand-made data: use Demonstration.from_csv",
        )
        units = header.get("units", {})
        if not isinstance(units, Mapping):
            raise FileFormatError(
                f"{str(p)!r}: the header's 'units' must be an object like "
                f'{{"position": "m", "time": "s"}}, got {type(units).__name__} {seen(units)}; '
                "write the file again"
            )
        for key in ("tool", "tool_arm", "source"):
            if key in header and not isinstance(header[key], str):
                raise FileFormatError(
                    f"{str(p)!r}: the header's {key!r} must be a string, got "
                    f"{type(header[key]).__name__} {seen(header[key])}; write the file again"
                )
        meta = header.get("metadata", {})
        if not isinstance(meta, Mapping):
            raise FileFormatError(
                f"{str(p)!r}: the header's 'metadata' must be an object, got "
                f"{type(meta).__name__} {seen(meta)}; write the file again"
            )
        expected_units = {"position": "m", "time": "s", "quaternion": "xyzw", "gripper": "0..1"}
        for key, unit in expected_units.items():
            if key in units and units[key] != unit:
                raise DemonstrationError(
                    f"{str(p)!r} declares {key} in {seen(units[key])}; tooluse reads {key} in "
                    f"{unit!r}: convert the columns and the units entry"
                )
        try:
            return cls.from_columns(
                cols,
                tool=header["tool"],
                tool_arm=header["tool_arm"],
                source=header.get("source", ""),
                metadata=meta,
            )
        except FileFormatError as exc:
            raise FileFormatError(f"{str(p)!r}: {exc}") from exc

    @classmethod
    def from_csv(
        cls,
        path: str | os.PathLike[str],
        *,
        tool: str,
        tool_arm: str,
        action_point: Pose | None = None,
    ) -> Demonstration:
        """Read hand-made data: a header row with the Parquet column names, one row a sample."""
        p = input_path(path, "CSV file")
        if p.is_dir():
            raise FileFormatError(f"CSV file {str(p)!r} is a folder; pass a .csv file")
        if not p.is_file():
            raise FileFormatError(f"CSV file {str(p)!r} does not exist")
        cols = _read_csv(p)
        try:
            return cls.from_columns(
                cols, tool=tool, tool_arm=tool_arm, source=f"csv:{p.name}",
                action_point=action_point,
            )
        except FileFormatError as exc:
            raise FileFormatError(f"{str(p)!r}: {exc}") from exc

    def to_csv(self, path: str | os.PathLike[str]) -> Path:
        cols = self.to_columns()
        names = list(cols)
        body = np.column_stack([np.asarray(cols[k], dtype=np.float64) for k in names])
        with atomic_path(path) as tmp:
            np.savetxt(tmp, body, delimiter=",", header=",".join(names), comments="", fmt="%.17g")
        return Path(path)


def _kind_name(arr: NDArray[Any]) -> str:
    """What a column holds, for a message: 'strings', 'lists', 'structs', ... or its dtype."""
    if arr.dtype.kind == "O":
        sample = arr.ravel()[:1000]
        kinds = sorted({type(v).__name__ for v in sample if v is not None})
        names = {"str": "strings", "bytes": "bytes", "ndarray": "lists", "list": "lists",
                 "dict": "structs", "bool": "booleans"}
        found = [names.get(k, f"{k} values") for k in kinds]
        if any(v is None for v in sample):
            found.append("nulls")
        return ", ".join(found) or "nulls"
    if arr.dtype.kind in "US":
        return "strings"
    if arr.dtype.kind == "V":
        return "structs"
    return f"{arr.dtype} values"


def _column(name: str, values: object, n: int, kind: str = "number") -> FloatArray:
    """One column as float64 ``(n,)`` (or bool for an activation column), else a
    FileFormatError naming the column and the type found."""
    try:
        arr = np.asarray(values)
    except (ValueError, TypeError) as exc:
        raise FileFormatError(
            f"column {name!r} is not a flat column of numbers ({exc}); write one number per "
            "sample"
        ) from exc
    if arr.ndim != 1:
        raise FileFormatError(
            f"column {name!r} must be one-dimensional (one value per sample), got shape "
            f"{arr.shape}"
        )
    if len(arr) != n:
        raise FileFormatError(
            f"column {name!r} has {len(arr)} values but 'time' has {n}; every column needs "
            "one value per sample"
        )
    if arr.dtype.kind == "b":
        if kind == "activation":
            return arr
        raise FileFormatError(f"column {name!r} holds booleans; it must hold numbers")
    if arr.dtype.kind == "O" and len(arr) and all(
        isinstance(v, bool | np.bool_) for v in arr
    ) and kind == "activation":
        return arr.astype(bool)
    if arr.dtype.kind not in "iuf":
        want = "booleans or numbers (0/1)" if kind == "activation" else "numbers"
        raise FileFormatError(f"column {name!r} holds {_kind_name(arr)}; it must hold {want}")
    return np.asarray(arr, dtype=np.float64)


def _time_column(values: object) -> FloatArray:
    """The ``time`` column in seconds: numbers as they are; timestamps (any unit) as seconds
    from the first sample; durations as seconds."""
    try:
        raw = np.asarray(values)
    except (ValueError, TypeError) as exc:
        raise FileFormatError(f"column 'time' is not a flat column of numbers ({exc})") from exc
    if raw.ndim == 1 and raw.dtype.kind == "M":
        if len(raw) and np.any(np.isnat(raw)):
            raise FileFormatError(
                f"column 'time' has a null timestamp at sample {int(np.argmax(np.isnat(raw)))}; "
                "drop that sample"
            )
        if len(raw) == 0:
            return np.zeros(0)
        return np.asarray((raw - raw[0]) / np.timedelta64(1, "s"), dtype=np.float64)
    if raw.ndim == 1 and raw.dtype.kind == "m":
        if np.any(np.isnat(raw)):
            raise FileFormatError("column 'time' has a null duration; drop that sample")
        return np.asarray(raw / np.timedelta64(1, "s"), dtype=np.float64)
    return _column("time", raw, len(raw) if raw.ndim == 1 else -1)


def _read_csv(p: Path) -> dict[str, FloatArray]:
    """A CSV with a header row of column names, then one row of numbers per sample
    (``*_active`` may hold true/false); every failure is a FileFormatError."""
    import csv

    try:
        with p.open(encoding="utf-8", newline="") as fh:
            rows = [r for r in csv.reader(fh) if r and any(c.strip() for c in r)]
    except (UnicodeDecodeError, csv.Error) as exc:
        raise FileFormatError(f"{str(p)!r} is not a text CSV file ({exc})") from exc
    if not rows:
        raise FileFormatError(
            f"{str(p)!r} is empty; a demonstration CSV has a header row naming the columns "
            "(see docs/formats.md) and one row per sample"
        )
    names = [c.strip() for c in rows[0]]
    if names and names[0].startswith("#"):
        names[0] = names[0].lstrip("#").strip()
    if any(not c for c in names) or len(set(names)) != len(names):
        raise FileFormatError(
            f"{str(p)!r} has a header row with empty or repeated column names: {names[:40]}"
        )
    body = rows[1:]
    if not body:
        raise FileFormatError(f"{str(p)!r} has a header row but no samples")
    cols: dict[str, list[Any]] = {c: [] for c in names}
    for i, row in enumerate(body, start=2):
        if len(row) != len(names):
            raise FileFormatError(
                f"{str(p)!r} line {i} has {len(row)} values; the header names {len(names)} "
                "columns"
            )
        for name, cell in zip(names, row, strict=True):
            text = cell.strip()
            try:
                value: Any = float(text)
            except ValueError:
                low = text.lower()
                if name.endswith("_active") and low in ("true", "false"):
                    value = 1.0 if low == "true" else 0.0
                else:
                    what = "is empty" if not text else f"holds {text[:40]!r}, not a number"
                    raise FileFormatError(
                        f"{str(p)!r} line {i}: column {name!r} {what}; write one number per "
                        "cell"
                    ) from None
            cols[name].append(value)
    return {name: np.asarray(values, dtype=np.float64) for name, values in cols.items()}


#: Metadata key of a demonstration whose teacher's own run failed and that was kept all the
#: same (``tooluse sim teach --keep-failed``): ``{"reason": ..., "message": ...}``.
FAILED_DEMONSTRATION_KEY = "failed_demonstration"


def demonstration_failure(demo: Demonstration) -> str | None:
    """Why ``demo`` is a failed demonstration, or None when it is not one: it is marked
    :data:`FAILED_DEMONSTRATION_KEY`, or the monitor's verdict on the teacher's run that it
    records (``metadata["monitor"]``) is a failure. A recording without a verdict (a bag,
    a CSV) is not a failed demonstration."""
    meta = demo.metadata if isinstance(demo.metadata, Mapping) else {}
    marked = meta.get(FAILED_DEMONSTRATION_KEY)
    if marked:
        reason = marked.get("reason") if isinstance(marked, Mapping) else marked
        return f"marked a failed demonstration ({str(reason)[:120]})"
    monitor = meta.get("monitor")
    if isinstance(monitor, Mapping) and monitor.get("success") is False:
        return f"the teacher's run failed: {str(monitor.get('failure_reason'))[:80]}"
    return None


def check_not_failed(demo: Demonstration, what: str = "the demonstration",
                     allow: str = "allow_failed=True") -> Demonstration:
    """``demo``, unless it is a failed demonstration (:func:`demonstration_failure`): then
    a DemonstrationError saying so and how to learn from it all the same (``allow``)."""
    why = demonstration_failure(demo)
    if why is not None:
        raise DemonstrationError(
            f"{what} is a failed demonstration ({why}): a model learned from it does not do "
            f"the task; teach it again (tooluse sim teach), or pass {allow} to learn from it "
            "all the same"
        )
    return demo


def load_demonstration(path: str | os.PathLike[str], **csv_options: Any) -> Demonstration:
    """Load a ``.parquet`` (native) or ``.csv`` (needs ``tool=`` and ``tool_arm=``) file."""
    path = input_path(path, "demonstration file")
    if str(path).lower().endswith(".csv"):
        return Demonstration.from_csv(path, **csv_options)
    return Demonstration.from_parquet(path)


__all__ = [
    "DEMO_SCHEMA_VERSION",
    "FAILED_DEMONSTRATION_KEY",
    "ArmRecording",
    "Demonstration",
    "check_not_failed",
    "demonstration_failure",
    "load_demonstration",
    "unit_rows",
]
