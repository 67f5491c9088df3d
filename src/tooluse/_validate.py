"""One validation layer for the public boundary: types, shapes, finiteness, ranges, sizes.

Public functions and classes call these helpers on what a user hands them, *before* any
numerics run or any array is allocated, so that bad input ends in a
:class:`~tooluse.errors.ValidationError` naming the input, the value seen and the fix,
never in NaN, a ``TypeError`` deep inside numpy, or an allocation the kernel kills.
The numerics behind the boundary trust what they are given.

The numeric limits are the named constants below; ``docs/errors.md`` ("Errors and limits")
lists them with their reasons. Each limit is far outside anything a tool-use demonstration
or plan needs, and inside what float64 arithmetic and the machine's memory carry.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tooluse.errors import ValidationError

FloatArray = NDArray[np.float64]

# -- sizes -------------------------------------------------------------------------------
#: Most samples one rollout (one DMP rollout, one plan segment) may have: ``duration / dt``.
MAX_ROLLOUT_SAMPLES = 200_000
#: Most rows a whole plan may have (both arms share the rows; ~350 bytes a row).
MAX_PLAN_SAMPLES = 500_000
#: Most samples a DMP may be fitted to (longer recordings: downsample them first).
MAX_FIT_SAMPLES = 100_000
#: Smallest spacing of two demonstrated samples, as a fraction of the median spacing: a
#: closer pair is a timestamp glitch, and the spline through it swings without bound.
MIN_SAMPLE_SPACING = 1e-3
#: Largest DMP basis (``n_basis``); ``n_basis="auto"`` tries at most 400.
MAX_N_BASIS = 1000

# -- time --------------------------------------------------------------------------------
#: Smallest and largest time step (s) of a rollout, a plan or one online ``step``.
MIN_DT = 1e-5
MAX_DT = 10.0
#: Shortest and longest duration (s) of a DMP (demonstrated or asked for) and of a plan
#: segment; a duration of exactly 0 (an instantaneous segment) stays allowed in plans.
MIN_DURATION = 1e-3
MAX_DURATION = 3600.0
#: Range of a plan's ``duration_scale`` (a 100x faster to a 100x slower replay).
MIN_DURATION_SCALE = 1e-2
MAX_DURATION_SCALE = 1e2

# -- magnitudes ----------------------------------------------------------------------------
#: Largest absolute value of a DMP position, goal or velocity component (m, m/s, or the
#: unit of the data a generic position DMP is given).
MAX_MAGNITUDE = 1e6
#: Largest norm of an angular velocity given to a DMP (rad/s).
MAX_ANGULAR_VELOCITY = 1e3
#: Range of the DMP gains: stiffness ``K``, damping ``D``, phase decay ``alpha``, goal
#: filter ``alpha_goal`` (dimensionless, in units of the duration).
GAIN_RANGE: tuple[float, float] = (1e-2, 1e6)
DAMPING_RANGE: tuple[float, float] = (1e-2, 1e4)
DECAY_RANGE: tuple[float, float] = (1e-2, 1e3)

#: Longest representation of a seen value in a message (messages stay one line).
_SEEN_CHARS = 60


def seen(value: object) -> str:
    """A short, one-line representation of ``value`` for an error message.

    Huge integers (whose ``repr`` itself fails beyond 4300 digits), long sequences and
    multi-line array reprs are summarised, never printed whole.
    """
    if isinstance(value, bool) or value is None:
        return repr(value)
    if isinstance(value, int) and value.bit_length() > 64:
        return f"an integer of {len(str(value)) if value.bit_length() < 10_000 else 'many'} digits"
    if isinstance(value, np.ndarray):
        if value.size > 8:
            return f"an array of shape {value.shape} ({value.dtype})"
        text = np.array2string(value, separator=", ", max_line_width=10_000)
    elif isinstance(value, str | bytes):
        text = repr(value)
    elif isinstance(value, list | tuple) and len(value) > 8:
        return f"a {type(value).__name__} of {len(value)} items"
    else:
        try:
            text = repr(value)
        except Exception:  # a repr that fails must not hide the real error
            text = f"a {type(value).__name__}"
    text = " ".join(text.split())
    if len(text) > _SEEN_CHARS:
        text = text[: _SEEN_CHARS - 3] + "..."
    return text


def _fail(name: str, want: str, value: object, fix: str = "") -> ValidationError:
    tail = f"; {fix}" if fix else ""
    return ValidationError(f"{name} must be {want}, got {seen(value)}{tail}")


def is_number(value: object) -> bool:
    """A real scalar: Python or numpy int/float, not a bool, a string or an array."""
    if type(value) is float or type(value) is int:  # the common case, without ABC checks
        return True
    if isinstance(value, bool | np.bool_):
        return False
    if isinstance(value, numbers.Real):
        return True
    return isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf"


def as_float(
    name: str,
    value: object,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    unit: str = "",
    fix: str = "",
) -> float:
    """``value`` as a finite float in ``[low, high]`` (``(low, high]`` with ``low_open``)."""
    if type(value) is float and (  # the common case: no message to build
        (low is None or (value > low if low_open else value >= low))
        and (high is None or value <= high) and math.isfinite(value)
    ):
        return value
    u = f" {unit}" if unit else ""
    if low is not None and high is not None:
        want = f"a number in {'(' if low_open else '['}{low:g}, {high:g}]{u}"
    elif low is not None:
        want = f"a number {'>' if low_open else '>='} {low:g}{u}"
    elif high is not None:
        want = f"a number <= {high:g}{u}"
    else:
        want = f"a finite number{u}"
    if not is_number(value):
        raise _fail(name, want, value, fix)
    try:
        v = float(value)  # type: ignore[arg-type]
    except OverflowError as exc:  # an int beyond float range
        raise _fail(name, want, value, fix) from exc
    bad = (
        not math.isfinite(v)
        or (low is not None and (v <= low if low_open else v < low))
        or (high is not None and v > high)
    )
    if bad:
        raise _fail(name, want, value, fix)
    return v


def as_int(
    name: str, value: object, *, low: int | None = None, high: int | None = None, fix: str = ""
) -> int:
    """``value`` as an int in ``[low, high]`` (Python or numpy integers; not bools or floats)."""
    if low is not None and high is not None:
        want = f"an integer in [{low}, {high}]"
    elif low is not None:
        want = f"an integer >= {low}"
    else:
        want = "an integer"
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
        raise _fail(name, want, value, fix)
    v = int(value)
    if (low is not None and v < low) or (high is not None and v > high):
        raise _fail(name, want, value, fix)
    return v


#: Seeds are integers in [0, SEED_MAX] (numpy's SeedSequence takes any non-negative int;
#: a bound keeps a typo of a thousand digits from being one).
SEED_MAX = 2**64 - 1


def check_seed(name: str, value: object) -> int | np.random.Generator:
    """A seed: an integer in [0, 2**64 - 1], or a ``numpy.random.Generator`` as it is."""
    if isinstance(value, np.random.Generator):
        return value
    return as_int(name, value, low=0, high=SEED_MAX,
                  fix="pass a whole number >= 0 (or a numpy Generator)")


def as_array(
    name: str,
    value: object,
    shape: tuple[int | None, ...] | None = None,
    *,
    max_abs: float | None = None,
    fix: str = "",
) -> FloatArray:
    """``value`` as a finite float64 array of ``shape`` (``None`` entries: any length).

    Rejects strings, ragged nested lists, object, bool and complex data (numpy would
    parse ``["1", "2"]`` as numbers and ``True`` as 1.0), NaN/inf and, with ``max_abs``,
    entries beyond it.
    """
    if shape is None:
        want = "an array of numbers"
        want_shape = "any"
    else:
        dims = ["N" if s is None else str(s) for s in shape]
        want_shape = "(" + ", ".join(dims) + (",)" if len(dims) == 1 else ")")
        want = f"an array of numbers of shape {want_shape}"
    if isinstance(value, str | bytes | Mapping):
        raise _fail(name, want, value, fix)
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nesting, unconvertible objects
        raise ValidationError(
            f"{name} must be {want}, got {seen(value)} "
            f"(not a rectangular array of numbers){'; ' + fix if fix else ''}"
        ) from exc
    if raw.dtype.kind not in "iuf":
        raise ValidationError(
            f"{name} must hold numbers, got {seen(value)} (dtype {raw.dtype}); "
            f"{fix or 'pass an array of floats'}"
        )
    arr = np.asarray(raw, dtype=np.float64)
    if shape is not None:
        ok = arr.ndim == len(shape) and all(
            w is None or g == w for g, w in zip(arr.shape, shape, strict=False)
        )
        if not ok:
            raise ValidationError(
                f"{name} must have shape {want_shape}, got shape {arr.shape}"
                f"{'; ' + fix if fix else ''}"
            )
    finite = np.isfinite(arr)
    if not finite.all():
        index = tuple(int(i) for i in np.argwhere(~finite)[0])
        raise ValidationError(
            f"{name} has a non-finite value {float(arr[index])!r} at index {_index(index)}; "
            f"{fix or 'pass finite numbers'}"
        )
    if max_abs is not None and arr.size and float(np.max(np.abs(arr))) > max_abs:
        index = tuple(int(i) for i in np.unravel_index(int(np.argmax(np.abs(arr))), arr.shape))
        raise ValidationError(
            f"{name} has the value {float(arr[index])!r} at index {_index(index)}, beyond the "
            f"limit |value| <= {max_abs:g}; {fix or 'check the units of the data'}"
        )
    return arr


def _index(index: tuple[int, ...]) -> str:
    return str(index[0]) if len(index) == 1 else str(index)


def check_mapping(name: str, value: object, fix: str = "") -> Mapping[Any, Any]:
    """``value`` if it is a mapping (a dict), else a ValidationError."""
    if not isinstance(value, Mapping):
        raise _fail(name, "a mapping (dict)", value, fix)
    return value


def check_instance(name: str, value: object, kind: type, fix: str = "") -> Any:
    """``value`` if it is an instance of ``kind``."""
    if not isinstance(value, kind):
        raise ValidationError(
            f"{name} must be a {kind.__module__}.{kind.__qualname__}, got "
            f"{type(value).__name__} {seen(value)}{'; ' + fix if fix else ''}"
        )
    return value


# -- the named limits as checks ------------------------------------------------------------
def check_dt(name: str, value: object) -> float:
    """A time step (s) in ``[MIN_DT, MAX_DT]``."""
    return as_float(name, value, low=MIN_DT, high=MAX_DT, unit="s",
                    fix="pass a time step in seconds (e.g. 0.01)")


def check_duration(name: str, value: object) -> float:
    """A duration (s) in ``[MIN_DURATION, MAX_DURATION]``."""
    return as_float(name, value, low=MIN_DURATION, high=MAX_DURATION, unit="s",
                    fix="pass a duration in seconds")


def check_duration_scale(name: str, value: object) -> float:
    """A time scaling factor in ``[MIN_DURATION_SCALE, MAX_DURATION_SCALE]``."""
    return as_float(name, value, low=MIN_DURATION_SCALE, high=MAX_DURATION_SCALE,
                    fix="1 replays at the demonstrated speed, 2 twice as slow")


def check_n_basis(name: str, value: object) -> int:
    """A basis size in ``[1, MAX_N_BASIS]``."""
    return as_int(name, value, low=1, high=MAX_N_BASIS,
                  fix="50 reproduces a smooth demonstration well")


def rollout_samples(duration: float, dt: float, what: str = "the rollout") -> int:
    """The number of steps ``ceil(duration / dt)`` of a rollout, or a ValidationError when
    it exceeds :data:`MAX_ROLLOUT_SAMPLES` (checked before anything is allocated)."""
    ratio = duration / dt
    if not ratio <= MAX_ROLLOUT_SAMPLES:
        raise ValidationError(
            f"{what} would have {ratio:.3g} samples (duration {duration:g} s / dt {dt:g} s), "
            f"more than the limit of {MAX_ROLLOUT_SAMPLES}; pass a larger dt or a shorter "
            "duration"
        )
    return max(1, math.ceil(ratio - 1e-9))


def check_size(name: str, n: int, limit: int, fix: str) -> int:
    """``n`` if it is at most ``limit``, else a ValidationError (a size before allocating)."""
    if n > limit:
        raise ValidationError(f"{name} is {n}, more than the limit of {limit}; {fix}")
    return n


__all__ = [
    "DAMPING_RANGE",
    "DECAY_RANGE",
    "GAIN_RANGE",
    "MAX_ANGULAR_VELOCITY",
    "MAX_DT",
    "MAX_DURATION",
    "MAX_DURATION_SCALE",
    "MAX_FIT_SAMPLES",
    "MAX_MAGNITUDE",
    "MAX_N_BASIS",
    "MAX_PLAN_SAMPLES",
    "MAX_ROLLOUT_SAMPLES",
    "MIN_DT",
    "MIN_DURATION",
    "MIN_DURATION_SCALE",
    "MIN_SAMPLE_SPACING",
    "as_array",
    "as_float",
    "as_int",
    "check_dt",
    "check_duration",
    "check_duration_scale",
    "check_instance",
    "check_mapping",
    "check_n_basis",
    "check_size",
    "is_number",
    "rollout_samples",
    "seen",
]
