"""Shared pieces of the fuzz suite: the hypothesis profiles, the contract, junk values.

Profiles: ``fuzz-ci`` (the default: deterministic, ``derandomize=True``, the example
counts given per test, about 2,000 cases in all) and ``fuzz`` (10x the examples, random,
selected with ``TOOLUSE_FUZZ=1``; ``make fuzz``). The contract every entry point is held to:

* it succeeds, and what it returns or writes holds no NaN/inf; or
* it raises a :class:`~tooluse.errors.ToolUseError` (library) or exits with code 2 and one
  line on stderr (CLI), leaving every file that existed before unchanged.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
from hypothesis import HealthCheck, event, settings
from hypothesis import strategies as st

from tooluse.errors import ToolUseError

FUZZ = os.environ.get("TOOLUSE_FUZZ", "") not in ("", "0")
MULTIPLIER = 10 if FUZZ else 1
_COMMON: dict[str, Any] = {
    "deadline": None,
    "database": None,
    "suppress_health_check": [
        HealthCheck.too_slow,
        HealthCheck.data_too_large,
        HealthCheck.filter_too_much,
        HealthCheck.function_scoped_fixture,
    ],
}
settings.register_profile("fuzz-ci", derandomize=True, **_COMMON)
settings.register_profile("fuzz", derandomize=False, **_COMMON)
PROFILE = "fuzz" if FUZZ else "fuzz-ci"

#: Cases run in this session, per test (reported at the end of the run).
CASES: dict[str, int] = {}


def fuzz_settings(examples: int) -> settings:
    """The settings of one fuzz test: ``examples`` in CI, 10x under ``TOOLUSE_FUZZ=1``."""
    return settings(settings.get_profile(PROFILE), max_examples=examples * MULTIPLIER)


def count(name: str) -> None:
    CASES[name] = CASES.get(name, 0) + 1


# -- the contract ------------------------------------------------------------------------------
def library_call(fn: Callable[[], Any]) -> tuple[Any, ToolUseError | None]:
    """Run ``fn``: its result, or the ToolUseError it raised (anything else propagates:
    a bug). The error's message must be one line."""
    try:
        out = fn()
    except ToolUseError as exc:
        event(f"rejected: {type(exc).__name__}: {str(exc)[:50]}")
        text = str(exc)
        assert text.strip(), f"{type(exc).__name__} without a message"
        assert "\n" not in text, f"multi-line message: {text!r}"
        return None, exc
    event("accepted")
    return out, None


def assert_finite(what: str, value: Any) -> None:
    """No NaN/inf anywhere in ``value`` (arrays, numbers, dataclasses, dicts, lists)."""
    for path, x in _numbers(what, value, 0):
        assert math.isfinite(x), f"{path} is {x!r} in an accepted output"


def _numbers(path: str, value: Any, depth: int) -> Iterator[tuple[str, float]]:
    if depth > 8:
        return
    if isinstance(value, bool | str | bytes) or value is None:
        return
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "fc":
            bad = ~np.isfinite(value)
            if bad.any():
                i = tuple(int(k) for k in np.argwhere(bad)[0])
                yield f"{path}{list(i)}", float(value[i])
        return
    if isinstance(value, int | float | np.floating | np.integer):
        yield path, float(value)
        return
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _numbers(f"{path}.{k}", v, depth + 1)
        return
    if isinstance(value, list | tuple):
        for k, v in enumerate(value):
            yield from _numbers(f"{path}[{k}]", v, depth + 1)
        return
    fields = getattr(value, "__dataclass_fields__", None)
    if fields is not None:
        for name in fields:
            if not name.startswith("_"):
                yield from _numbers(f"{path}.{name}", getattr(value, name, None), depth + 1)


def snapshot(folder: Path) -> dict[str, bytes | None]:
    """Every file under ``folder`` with its bytes (None for a symlink's own entry)."""
    out: dict[str, bytes | None] = {}
    for p in sorted(folder.rglob("*")):
        rel = str(p.relative_to(folder))
        if p.is_symlink():
            out[rel] = None
        elif p.is_file():
            with contextlib.suppress(OSError):
                out[rel] = p.read_bytes()
    return out


def assert_unchanged(before: dict[str, bytes | None], after: dict[str, bytes | None]) -> None:
    for name, data in before.items():
        assert name in after, f"{name} was deleted by a failed command"
        assert after[name] == data, f"{name} was changed by a failed command"


def run_cli(argv: list[str]) -> tuple[int, str, str]:
    """``tooluse.cli.main(argv)`` in-process: exit code, stdout, stderr."""
    from tooluse.cli import main

    out, err = io.StringIO(), io.StringIO()
    code: int = 0
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            main(argv)
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    return code, out.getvalue(), err.getvalue()


def run_cli_in(folder: Path, argv: list[str]) -> tuple[int, str, str]:
    """:func:`run_cli` with ``folder`` as the working folder (restored afterwards), so that
    relative paths in ``argv`` name files of a sandbox."""
    cwd = os.getcwd()
    os.chdir(folder)
    try:
        return run_cli(argv)
    finally:
        os.chdir(cwd)


_USAGE_OK = os.environ.get("TOOLUSE_FUZZ_USAGE_OK") == "1"  # exploration only


def assert_cli_contract(argv: list[str], code: int, stderr: str) -> None:
    """Exit 0, or exit 2 with one line on stderr; exit 1 (a bug) fails with the traceback."""
    assert code in (0, 2), f"tooluse {argv} exited {code}:\n{stderr}"
    if code == 2 and _USAGE_OK and ("Usage:" in stderr or "Error ─" in stderr):
        return
    if code == 2:
        lines = [line for line in stderr.splitlines() if line.strip()]
        assert len(lines) == 1, f"tooluse {argv}: exit 2 with {len(lines)} lines:\n{stderr}"


# -- junk ------------------------------------------------------------------------------------
#: Floats a user or a file may hand over: ordinary, tiny, huge, NaN, inf, negative zero.
weird_floats = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, -1e-300, 1e300, -1e300, 1e-9, 1e9, 1e12, 5e-324,
                     math.nan, math.inf, -math.inf, 1.0, 0.5, 2.0, 0.01]),
)
weird_ints = st.one_of(
    st.integers(min_value=-(10**6), max_value=10**7),
    st.sampled_from([0, -1, 1, 2**31, 2**63, 10**7]),
    # huge integers (a 5,000-digit one cannot even be printed); built, so reprs stay short
    st.sampled_from([400, -400, 5000, -5000]).map(lambda k: (10 ** abs(k)) * (1 if k > 0 else -1)),
)
junk_scalars = st.one_of(
    weird_floats,
    weird_ints,
    st.booleans(),
    st.none(),
    st.text(max_size=8),
    st.sampled_from(["abc", "", "nan", "1e9", "left", "auto", "0.01"]),
    st.binary(max_size=4),
)
junk = st.recursive(
    junk_scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4),
        st.dictionaries(st.text(max_size=5), inner, max_size=3),
    ),
    max_leaves=8,
)


def deep_list(depth: int) -> Any:
    out: Any = []
    for _ in range(depth):
        out = [out]
    return out


def mostly(valid: st.SearchStrategy[Any], bad: st.SearchStrategy[Any],
           p_valid: float = 0.85) -> st.SearchStrategy[Any]:
    """``valid`` with probability about ``p_valid``, else ``bad`` (so that several
    arguments are often valid together and the accepted paths get exercised too)."""
    cut = round(p_valid * 100)
    return st.integers(0, 99).flatmap(lambda k: valid if k < cut else bad)


def log_uniform(low: float, high: float) -> st.SearchStrategy[float]:
    """Floats spread evenly in log scale over ``[low, high]`` (both > 0)."""
    return st.floats(math.log10(low), math.log10(high)).map(
        lambda e: min(max(float(10.0**e), low), high))
