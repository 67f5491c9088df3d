"""Poses, rigid transforms and frame changes.

Conventions (see ``docs/conventions.md``):

* positions in metres, quaternions as unit ``[x, y, z, w]`` (ROS and scipy order);
* a transform is named ``target_from_source``: it maps coordinates expressed in the
  *source* frame into the *target* frame, and transforms compose as
  ``a_from_c = a_from_b @ b_from_c``.

Rotations are handled by :class:`scipy.spatial.transform.Rotation`; this module adds
validation at the boundary and the batched forms the rest of tooluse uses.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from tooluse._validate import MAX_MAGNITUDE, seen
from tooluse.errors import ValidationError

FloatArray = NDArray[np.float64]

#: Largest deviation of ``|q|`` from 1 accepted as "unit" (then renormalised).
QUATERNION_NORM_TOLERANCE = 1e-3


def _as_float_array(name: str, values: ArrayLike) -> FloatArray:
    """``values`` as float64; strings, ragged lists, objects, bools and complex numbers are a
    ValidationError (numpy would parse ``"1"`` and ``True`` as numbers)."""
    if isinstance(values, np.ndarray) and values.dtype == np.float64:
        return values
    if isinstance(values, str | bytes):
        raise ValidationError(f"{name} must be an array of numbers, got {seen(values)}")
    try:
        raw = np.asarray(values)
    except (TypeError, ValueError) as exc:
        raise ValidationError(
            f"{name} must be a rectangular array of numbers, got {seen(values)}"
        ) from exc
    if raw.dtype.kind not in "iuf":
        raise ValidationError(
            f"{name} must hold numbers, got {seen(values)} (dtype {raw.dtype}); "
            "pass an array of floats"
        )
    return np.asarray(raw, dtype=np.float64)


def check_finite(name: str, values: ArrayLike) -> FloatArray:
    """Return ``values`` as float64, or raise naming the first non-finite entry."""
    arr = _as_float_array(name, values)
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        index = tuple(int(i) for i in bad)
        raise ValidationError(
            f"{name} has a non-finite value {arr[index]!r} at index {index}; "
            "remove or interpolate the missing samples"
        )
    return arr


def check_shape(name: str, values: ArrayLike, shape: tuple[int | None, ...]) -> FloatArray:
    """Return ``values`` as a finite float64 array of ``shape`` (``None`` = any length)."""
    arr = _as_float_array(name, values)
    ok = arr.ndim == len(shape) and all(
        want is None or got == want for got, want in zip(arr.shape, shape, strict=False)
    )
    if not ok:
        dims = ["N" if s is None else str(s) for s in shape]
        pretty = f"({dims[0]},)" if len(dims) == 1 else "(" + ", ".join(dims) + ")"
        raise ValidationError(f"{name} must have shape {pretty}, got {arr.shape}")
    return check_finite(name, arr)


def check_quaternions(name: str, quaternions: ArrayLike) -> FloatArray:
    """Validate unit quaternions ``(..., 4)`` in xyzw order and return them renormalised.

    Quaternions whose norm is off by more than :data:`QUATERNION_NORM_TOLERANCE` are
    rejected: that is almost always wxyz/xyzw confusion or a corrupt value, not rounding.
    """
    q = check_finite(name, quaternions)
    if q.shape[-1:] != (4,):
        raise ValidationError(f"{name} must end in 4 components [x, y, z, w], got shape {q.shape}")
    with np.errstate(over="ignore"):  # a huge component: an inf norm, refused below
        norms = np.linalg.norm(q, axis=-1)
    bad = np.abs(norms - 1.0) > QUATERNION_NORM_TOLERANCE
    if np.any(bad):
        index = tuple(int(i) for i in np.argwhere(np.atleast_1d(bad))[0])
        seen = float(np.atleast_1d(norms)[index])
        raise ValidationError(
            f"{name} is not a unit quaternion at index {index} (norm {seen:.6g}); "
            "pass unit quaternions in [x, y, z, w] order"
        )
    return q / norms[..., None]


def make_quaternions_continuous(quaternions: ArrayLike) -> FloatArray:
    """Flip signs so consecutive quaternions share a hemisphere (q and -q: one rotation)."""
    q = np.array(quaternions, dtype=np.float64, copy=True)
    if q.ndim != 2 or q.shape[1] != 4:
        raise ValidationError(f"quaternions must have shape (N, 4), got {q.shape}")
    if len(q) < 2:
        return q
    dots = np.einsum("ij,ij->i", q[1:], q[:-1])
    flips = np.concatenate([[1.0], np.cumprod(np.where(dots < 0.0, -1.0, 1.0))])
    return q * flips[:, None]


@dataclass(frozen=True)
class Pose:
    """A rigid transform ``parent_from_child``: position (m) and unit quaternion xyzw."""

    position: FloatArray
    quaternion: FloatArray

    def __post_init__(self) -> None:
        p = check_shape("Pose.position", self.position, (3,))
        if float(np.max(np.abs(p))) > MAX_MAGNITUDE:
            raise ValidationError(
                f"Pose.position must be within {MAX_MAGNITUDE:g} m of the origin, got "
                f"{seen(p)}; positions are in metres"
            )
        q = check_shape("Pose.quaternion", self.quaternion, (4,))
        q = check_quaternions("Pose.quaternion", q)
        p.setflags(write=False)
        q.setflags(write=False)
        object.__setattr__(self, "position", p)
        object.__setattr__(self, "quaternion", q)

    @classmethod
    def identity(cls) -> Pose:
        return cls(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))

    @classmethod
    def from_xyz_rpy(cls, xyz: ArrayLike, rpy: ArrayLike = (0.0, 0.0, 0.0)) -> Pose:
        """From a position and extrinsic roll-pitch-yaw angles (rad), as in URDF."""
        angles = check_shape("rpy", rpy, (3,))
        quat = Rotation.from_euler("xyz", angles).as_quat()
        return cls(check_shape("xyz", xyz, (3,)), quat)

    @classmethod
    def from_matrix(cls, matrix: ArrayLike) -> Pose:
        m = check_shape("matrix", matrix, (4, 4))
        return cls(m[:3, 3].copy(), Rotation.from_matrix(m[:3, :3]).as_quat())

    @property
    def rotation(self) -> Rotation:
        return Rotation.from_quat(self.quaternion.copy())

    def as_matrix(self) -> FloatArray:
        m = np.eye(4)
        m[:3, :3] = self.rotation.as_matrix()
        m[:3, 3] = self.position
        return m

    def inverse(self) -> Pose:
        inv = self.rotation.inv()
        return Pose(-inv.apply(self.position.copy()), inv.as_quat())

    def __matmul__(self, other: Pose) -> Pose:
        if not isinstance(other, Pose):
            return NotImplemented
        r = self.rotation
        return Pose(self.position + r.apply(other.position.copy()), (r * other.rotation).as_quat())

    def apply(self, points: ArrayLike) -> FloatArray:
        """Map points ``(3,)`` or ``(N, 3)`` from the child frame into the parent frame."""
        pts = np.array(points, dtype=np.float64)  # a copy: scipy refuses read-only buffers
        return np.asarray(self.position + self.rotation.apply(pts))

    def to_dict(self) -> dict[str, Any]:
        return {"position": self.position.tolist(), "quaternion_xyzw": self.quaternion.tolist()}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Pose:
        if not isinstance(data, Mapping):
            raise ValidationError(
                f"a pose must be a mapping with keys 'position' and 'quaternion_xyzw', got "
                f"{seen(data)}"
            )
        try:
            return cls(data["position"], data["quaternion_xyzw"])
        except KeyError as exc:
            keys = sorted(str(k) for k in data)
            raise ValidationError(
                f"a pose needs keys 'position' and 'quaternion_xyzw', got {seen(keys)}"
            ) from exc

    def distance_to(self, other: Pose) -> tuple[float, float]:
        """Position error (m) and rotation angle (rad) between two poses."""
        dp = float(np.linalg.norm(self.position - other.position))
        da = float((self.rotation.inv() * other.rotation).magnitude())
        return dp, da


def compose(
    a_pos: ArrayLike, a_quat: ArrayLike, b_pos: ArrayLike, b_quat: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Batched ``a_from_c = a_from_b @ b_from_c`` for ``(N, 3)``/``(N, 4)`` arrays (broadcast)."""
    ap, aq = _batch("a_pos", a_pos, 3), _batch("a_quat", a_quat, 4)
    bp, bq = _batch("b_pos", b_pos, 3), _batch("b_quat", b_quat, 4)
    try:
        ra, rb = Rotation.from_quat(aq), Rotation.from_quat(bq)
        pos = ap + ra.apply(bp)
        return pos, (ra * rb).as_quat()
    except ValueError as exc:  # shapes that do not broadcast
        raise ValidationError(f"compose: {' '.join(str(exc).split())}") from exc


def _batch(name: str, values: ArrayLike, width: int) -> FloatArray:
    """Finite ``(width,)`` or ``(N, width)`` float64 values (scipy normalises quaternions and
    refuses zero ones: that is a ValidationError of the caller)."""
    arr = check_finite(name, values)
    if arr.ndim not in (1, 2) or arr.shape[-1] != width:
        raise ValidationError(f"{name} must have shape ({width},) or (N, {width}), got {arr.shape}")
    return arr


def invert(pos: ArrayLike, quat: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Batched inverse of transforms given as positions ``(N, 3)`` and quaternions ``(N, 4)``."""
    p, q = _batch("pos", pos, 3), _batch("quat", quat, 4)
    try:
        inv = Rotation.from_quat(q).inv()
        return -inv.apply(p), inv.as_quat()
    except ValueError as exc:
        raise ValidationError(f"invert: {' '.join(str(exc).split())}") from exc


def yaw_pose(xyz: ArrayLike, yaw: float = 0.0) -> Pose:
    """A pose at ``xyz`` rotated by ``yaw`` (rad) about the world z axis."""
    return Pose.from_xyz_rpy(xyz, (0.0, 0.0, yaw))


__all__ = [
    "QUATERNION_NORM_TOLERANCE",
    "FloatArray",
    "Pose",
    "check_finite",
    "check_quaternions",
    "check_shape",
    "compose",
    "invert",
    "make_quaternions_continuous",
    "yaw_pose",
]
