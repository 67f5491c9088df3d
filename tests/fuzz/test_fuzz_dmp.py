"""Fuzz the DMP engine's public boundary: constructors, fit, rollout, start_state, step and
from_dict get junk and extreme numbers; each call succeeds with finite output or raises a
ToolUseError with a one-line message."""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
from fuzz_helpers import (
    assert_finite,
    count,
    fuzz_settings,
    junk,
    library_call,
    log_uniform,
    mostly,
    weird_floats,
    weird_ints,
)
from hypothesis import given
from hypothesis import strategies as st

from tooluse import _validate
from tooluse.dmp import OrientationDMP, PoseDMP, PositionDMP
from tooluse.frames import Pose

_T = np.linspace(0.0, 1.0, 60)
_X = np.stack([_T, np.sin(3.0 * _T), _T**2], axis=1)
_Q = np.stack([np.zeros(60), np.zeros(60), np.sin(0.4 * _T), np.cos(0.4 * _T)], axis=1)


@functools.cache
def _fitted() -> tuple[PositionDMP, OrientationDMP, PoseDMP]:
    return (PositionDMP(n_basis=20).fit(_T, _X), OrientationDMP(n_basis=20).fit(_T, _Q),
            PoseDMP(n_basis=20).fit(_T, _X, _Q))


numbers = st.one_of(weird_floats, weird_ints, junk)
maybe = st.one_of(st.none(), numbers)


@fuzz_settings(150)
@given(n_basis=mostly(st.integers(1, 60), st.one_of(weird_ints, junk)),
       basis=mostly(st.sampled_from(["fourier", "rbf"]), junk),
       k=mostly(st.none() | st.floats(1.0, 5000.0), maybe),
       d=mostly(st.none() | st.floats(1.0, 200.0), maybe),
       alpha=mostly(st.none() | st.floats(0.5, 50.0), maybe),
       alpha_goal=mostly(st.none() | st.floats(0.5, 50.0), maybe))
def test_constructor(n_basis: Any, basis: Any, k: Any, d: Any, alpha: Any,
                     alpha_goal: Any) -> None:
    count("dmp constructor")
    kwargs = {name: v for name, v in (("K", k), ("D", d), ("alpha", alpha),
                                      ("alpha_goal", alpha_goal)) if v is not None}
    dmp, err = library_call(lambda: PositionDMP(n_basis=n_basis, basis=basis, **kwargs))
    if err is None:
        assert 1 <= dmp.n_basis <= _validate.MAX_N_BASIS
        if dmp.n_basis <= 60:  # an accepted DMP learns and rolls out finite numbers
            traj = dmp.fit(_T, _X).rollout()
            assert_finite("rollout", traj)


def _scaled_times(draw: Any) -> Any:
    kind = draw(st.sampled_from(["scale", "nan", "shape", "junk", "unsorted", "dup"]
                                + ["ok"] * 6))
    t = _T.copy()
    if kind == "scale":
        return t * 10.0 ** draw(st.integers(-320, 308))
    if kind == "nan":
        t[draw(st.integers(0, 59))] = draw(st.sampled_from([np.nan, np.inf, -np.inf]))
        return t
    if kind == "shape":
        return draw(st.sampled_from([t[:3], t[:, None], np.stack([t, t]), t[:0], t[0]]))
    if kind == "junk":
        return draw(junk)
    if kind == "unsorted":
        i = draw(st.integers(0, 58))
        t[i], t[i + 1] = t[i + 1], t[i]
        return t
    if kind == "dup":
        i = draw(st.integers(0, 58))
        t[i + 1] = t[i] + draw(st.sampled_from([0.0, 1e-300, 1e-12, 1e-6]))
        return t
    return t


@st.composite
def times_and_positions(draw: Any) -> tuple[Any, Any]:
    t = _scaled_times(draw)
    kind = draw(st.sampled_from(["scale", "nan", "shape", "junk", "ragged", "dtype"]
                                + ["ok"] * 6))
    x: Any = _X.copy()
    if kind == "scale":
        x = x * 10.0 ** draw(st.integers(-320, 308))
    elif kind == "nan":
        x[draw(st.integers(0, 59)), draw(st.integers(0, 2))] = np.nan
    elif kind == "shape":
        x = draw(st.sampled_from([x[:, 0], x[:10], x[None], x[:, :0]]))
    elif kind == "junk":
        x = draw(junk)
    elif kind == "ragged":
        x = [list(row) for row in _X]
        x[draw(st.integers(0, 59))] = [1.0]
    elif kind == "dtype":
        x = draw(st.sampled_from([_X.astype(str), _X > 0.5, _X.astype(complex),
                                  _X.astype(object), _X.astype(np.float32)]))
    return t, x


@fuzz_settings(200)
@given(data=times_and_positions())
def test_fit(data: tuple[Any, Any]) -> None:
    count("dmp fit")
    t, x = data
    dmp, err = library_call(lambda: PositionDMP(n_basis=20).fit(t, x))
    if err is None:
        assert_finite("weights", dmp.weights_)
        assert_finite("rollout", dmp.rollout())


vectors = mostly(
    st.none() | st.lists(st.floats(-10, 10), min_size=3, max_size=3),
    st.lists(weird_floats, min_size=0, max_size=4) | junk,
)
durations = mostly(st.none() | log_uniform(1e-4, 5.0), weird_floats | junk)
dts = mostly(st.none() | log_uniform(1e-6, 2.0), weird_floats | junk)


@fuzz_settings(250)
@given(start=vectors, goal=vectors, duration=durations, dt=dts, v0=vectors, vg=vectors)
def test_position_rollout(start: Any, goal: Any, duration: Any, dt: Any, v0: Any,
                          vg: Any) -> None:
    count("dmp rollout")
    dmp = _fitted()[0]
    traj, err = library_call(lambda: dmp.rollout(start, goal, duration, dt, start_velocity=v0,
                                                 goal_velocity=vg))
    if err is None:
        assert len(traj.times) <= _validate.MAX_ROLLOUT_SAMPLES + 1
        assert_finite("rollout", traj)
    state, err = library_call(lambda: dmp.start_state(start, goal, duration, start_velocity=v0,
                                                      goal_velocity=vg))
    if err is None:
        assert_finite("state", state.zu)
        nxt, err = library_call(lambda: dmp.step(state, dt if dt is not None else 0.01, goal))
        if err is None:
            assert_finite("step", nxt.zu)


quaternions = mostly(
    st.none() | st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(
        lambda q: float(np.linalg.norm(q)) > 0.1),
    st.lists(weird_floats, min_size=3, max_size=5) | junk,
)
omegas = mostly(st.none() | st.lists(st.floats(-2000, 2000), min_size=3, max_size=3),
                st.lists(weird_floats, min_size=3, max_size=3) | junk)


def _unit(q: Any) -> Any:
    """Normalise a drawn 4-list when it has a usable norm (so that some quaternions pass)."""
    if isinstance(q, list) and len(q) == 4 and all(isinstance(v, float) for v in q):
        with np.errstate(over="ignore"):
            n = float(np.linalg.norm(q))
        if np.isfinite(n) and n > 0.1:
            return [v / n for v in q]
    return q


@fuzz_settings(200)
@given(start=quaternions, goal=quaternions, duration=durations, dt=dts, w0=omegas, wg=omegas)
def test_orientation_rollout(start: Any, goal: Any, duration: Any, dt: Any, w0: Any,
                             wg: Any) -> None:
    count("dmp orientation rollout")
    dmp = _fitted()[1]
    q0, qg = _unit(start), _unit(goal)
    traj, err = library_call(lambda: dmp.rollout(q0, qg, duration, dt, start_angular_velocity=w0,
                                                 goal_angular_velocity=wg))
    if err is None:
        assert_finite("rollout", traj)
        assert np.allclose(np.linalg.norm(traj.quaternions, axis=1), 1.0)


poses = mostly(
    st.none() | st.builds(lambda p, q: Pose(np.array(p), np.array(q) / np.linalg.norm(q)),
                          st.lists(st.floats(-3, 3), min_size=3, max_size=3),
                          st.lists(st.floats(0.1, 1), min_size=4, max_size=4)),
    junk,
)


@fuzz_settings(150)
@given(start=poses, goal=poses, duration=durations, dt=dts, v0=vectors, w0=omegas,
       state_junk=mostly(st.none(), junk), step_dt=mostly(st.floats(1e-5, 1.0),
                                                          weird_floats | junk))
def test_pose_rollout_and_step(start: Any, goal: Any, duration: Any, dt: Any, v0: Any, w0: Any,
                               state_junk: Any, step_dt: Any) -> None:
    count("dmp pose rollout/step")
    dmp = _fitted()[2]
    traj, err = library_call(lambda: dmp.rollout(start, goal, duration, dt, start_velocity=v0,
                                                 start_angular_velocity=w0))
    if err is None:
        assert_finite("rollout", traj)
    state, err = library_call(lambda: dmp.start_state(start, goal, duration))
    if err is None:
        target = state if state_junk is None else state_junk
        nxt, err = library_call(lambda: dmp.step(target, step_dt, goal))
        if err is None:
            assert_finite("step", nxt.core.zu)
            assert_finite("quaternion", nxt.quaternion)


def _mutate(d: Any, path: list[Any], value: Any) -> Any:
    if not path:
        return value
    if isinstance(d, dict) and path[0] in d:
        return {k: (_mutate(v, path[1:], value) if k == path[0] else v) for k, v in d.items()}
    if isinstance(d, list) and isinstance(path[0], int) and path[0] < len(d):
        return [(_mutate(v, path[1:], value) if i == path[0] else v) for i, v in enumerate(d)]
    return d


def _paths(d: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix]
    if isinstance(d, dict):
        for k, v in d.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(d, list) and d and not isinstance(d[0], list):
        out += [(*prefix, i) for i in range(min(len(d), 3))]
    elif isinstance(d, list) and d:
        out += _paths(d[0], (*prefix, 0))
    return out


@functools.cache
def _pose_dict() -> tuple[dict[str, Any], tuple[tuple[Any, ...], ...]]:
    d = _fitted()[2].to_dict()
    return d, tuple(_paths(d))


@fuzz_settings(150)
@given(data=st.data(), value=st.one_of(junk, weird_floats,
                                       st.sampled_from([[], {}, "x" * 100]),
                                       st.just(5000).map(lambda k: 10**k)))
def test_from_dict(data: Any, value: Any) -> None:
    count("dmp from_dict")
    d, paths = _pose_dict()
    path = data.draw(st.sampled_from(paths))
    mutated = _mutate(d, list(path), value)
    dmp, err = library_call(lambda: PoseDMP.from_dict(mutated))
    if err is None:
        traj, err = library_call(dmp.rollout)
        if err is None:
            assert_finite("rollout", traj)


@fuzz_settings(60)
@given(
    k=log_uniform(*_validate.GAIN_RANGE),
    d=st.one_of(st.none(), log_uniform(*_validate.DAMPING_RANGE)),
    alpha=log_uniform(*_validate.DECAY_RANGE),
    span=log_uniform(_validate.MIN_DURATION, _validate.MAX_DURATION),
    extent=log_uniform(1e-9, _validate.MAX_MAGNITUDE / 10),
    duration=log_uniform(_validate.MIN_DURATION, _validate.MAX_DURATION),
    samples=st.integers(1, 2000),
    goal=st.lists(st.floats(-_validate.MAX_MAGNITUDE, _validate.MAX_MAGNITUDE), min_size=3,
                  max_size=3),
    omega=st.lists(st.floats(-500, 500), min_size=3, max_size=3),
)
def test_inside_the_limits_is_finite(k: float, d: float | None, alpha: float, span: float,
                                     extent: float, duration: float, samples: int,
                                     goal: list[float], omega: list[float]) -> None:
    """Every input inside the documented ranges gives finite numbers (the limits are safe)."""
    count("dmp inside the limits")
    dmp = PoseDMP(n_basis=20, K=k, D=d, alpha=alpha, alpha_goal=alpha)
    dmp.fit(_T * span, _X * extent, _Q)
    dt = min(max(duration / samples, _validate.MIN_DT), _validate.MAX_DT)
    velocity = np.clip(np.array(goal) / duration, -_validate.MAX_MAGNITUDE, _validate.MAX_MAGNITUDE)
    traj = dmp.rollout(goal=Pose(np.array(goal), _Q[-1]), duration=duration, dt=dt,
                       start_velocity=velocity,
                       start_angular_velocity=omega)
    assert_finite("rollout", traj)
    assert np.allclose(np.linalg.norm(traj.quaternions, axis=1), 1.0)
    state = dmp.start_state(duration=duration)
    assert_finite("step", dmp.step(state, dt).core.zu)
