"""DMP engine benchmark: tooluse.dmp against movement_primitives and pydmps, same demos, one run.

A 1 s, 1000-sample demo (3-D position, pose, and two poses for a dual-arm motion), 50
basis functions per dimension everywhere. Times are medians of repeated batches
(``_common.time_call``); "fit (cold)" clears our cached least-squares operators first.
Our rollout reuses the DMP's cached forced response (it depends only on the weights and
the number of output steps, not on start, goal or duration): "rollout, cold" empties that
cache before every call, which is what the first rollout of a freshly fitted DMP costs.
Reproduction RMS is against the clean demo (for the noisy demo: 0.1 mm white noise on
every position coordinate, RMS against the clean curve and against the noisy samples).

Run: ``.venv/bin/python benchmarks/dmp.py`` (or ``make bench``).
"""

from __future__ import annotations

import os

# Single-threaded BLAS, set before numpy loads: every peer here is a Python loop, and on a
# small shared 2-core machine multi-threaded OpenBLAS makes a 1000x50 SVD ~15x *slower*
# under load. (Has no effect when numpy was imported earlier, e.g. by another benchmark.)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import sys
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import fmt_time, print_table, time_call
from tooluse.dmp import (
    PoseDMP,
    PositionDMP,
    _linear,
)

N_SAMPLES = 1000
DURATION = 1.0
N_BASIS = 50
NOISE = 1e-4  # m

#: targets from the issue (seconds, metres)
TARGETS = {
    ("3-D", "fit"): 3e-3,
    ("3-D", "rollout"): 1e-3,
    ("pose", "fit"): 3e-3,
    ("pose", "rollout"): 1.5e-3,
    ("3-D", "step"): 15e-6,
}


def demo_positions(seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, DURATION, N_SAMPLES)
    xi = t / DURATION
    mj = 10 * xi**3 - 15 * xi**4 + 6 * xi**5
    x0 = np.array([0.6, 0.2, 0.1]) + rng.normal(size=3) * 0.05
    g = x0 + np.array([0.1, -0.3, 0.15])
    x = x0 + np.outer(mj, g - x0)
    for k in (1, 2, 3):
        x += np.outer(np.sin(k * np.pi * xi) * np.sin(np.pi * xi), rng.normal(size=3) * 0.03)
    return t, x


def demo_quaternions(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    xi = np.linspace(0.0, 1.0, N_SAMPLES)
    mj = 10 * xi**3 - 15 * xi**4 + 6 * xi**5
    r0, r1 = rng.normal(size=3) * 0.4, rng.normal(size=3) * 0.4
    rv = r0 + np.outer(mj, r1 - r0) + np.outer(np.sin(np.pi * xi) ** 2, rng.normal(size=3) * 0.2)
    return np.asarray(Rotation.from_rotvec(rv).as_quat())


def rms(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2)))


def angle_rms(q1: np.ndarray, q2: np.ndarray) -> float:
    r1 = Rotation.from_quat(np.array(q1, copy=True))
    r2 = Rotation.from_quat(np.array(q2, copy=True))
    return float(np.sqrt(np.mean((r1.inv() * r2).magnitude() ** 2)))


def resample(t_src: np.ndarray, y: np.ndarray, t_dst: np.ndarray) -> np.ndarray:
    return np.stack([np.interp(t_dst, t_src, y[:, k]) for k in range(y.shape[1])], axis=1)


def wxyz(q: np.ndarray) -> np.ndarray:
    return np.asarray(q[:, [3, 0, 1, 2]])


def xyzw(q: np.ndarray) -> np.ndarray:
    return np.asarray(q[:, [1, 2, 3, 0]])


class Case:
    """One (library, problem) pair: fit, rollout, step callables and a reproduction check."""

    def __init__(
        self,
        library: str,
        problem: str,
        fit: Callable[[], Any],
        rollout: Callable[[], Any],
        step: Callable[[], Any] | None,
        reproduce: Callable[[bool], tuple[float, float, float]],
        fit_cold: Callable[[], Any] | None = None,
        rollout_cold: Callable[[], Any] | None = None,
    ) -> None:
        self.library, self.problem = library, problem
        self.fit, self.rollout, self.step, self.reproduce = fit, rollout, step, reproduce
        self.fit_cold, self.rollout_cold = fit_cold, rollout_cold


# -- tooluse -------------------------------------------------------------------------------
def _cold(fn: Callable[[], Any]) -> Callable[[], Any]:
    def run() -> Any:
        _linear.clear_caches()
        return fn()

    return run


def _uncached(dmps: list[Any]) -> Callable[[], Any]:
    def run() -> Any:
        for d in dmps:
            d._responses = _linear.ResponseCache()
        return [d.rollout() for d in dmps]

    return run


def ours_3d(t: np.ndarray, x: np.ndarray) -> Case:
    dmp = PositionDMP(n_basis=N_BASIS).fit(t, x)
    state = dmp.start_state()

    def reproduce(noisy: bool) -> tuple[float, float, float]:
        y = x + np.random.default_rng(1).normal(scale=NOISE, size=x.shape) if noisy else x
        p = PositionDMP(n_basis=N_BASIS).fit(t, y).rollout().positions
        return rms(p, x), rms(p, y), float("nan")

    fit = lambda: PositionDMP(n_basis=N_BASIS).fit(t, x)  # noqa: E731
    return Case(
        "tooluse", "3-D", fit, dmp.rollout, lambda: dmp.step(state, 1e-3), reproduce, _cold(fit),
        _uncached([dmp]),
    )  # fmt: skip


def ours_pose(t: np.ndarray, x: np.ndarray, q: np.ndarray) -> Case:
    dmp = PoseDMP(n_basis=N_BASIS).fit(t, x, q)
    state = dmp.start_state()

    def reproduce(noisy: bool) -> tuple[float, float, float]:
        y = x + np.random.default_rng(1).normal(scale=NOISE, size=x.shape) if noisy else x
        tr = PoseDMP(n_basis=N_BASIS).fit(t, y, q).rollout()
        return rms(tr.positions, x), rms(tr.positions, y), angle_rms(tr.quaternions, q)

    fit = lambda: PoseDMP(n_basis=N_BASIS).fit(t, x, q)  # noqa: E731
    return Case(
        "tooluse", "pose", fit, dmp.rollout, lambda: dmp.step(state, 1e-3), reproduce, _cold(fit),
        _uncached([dmp]),
    )  # fmt: skip


def ours_dual(t: np.ndarray, xs: list[np.ndarray], qs: list[np.ndarray]) -> Case:
    dmps = [PoseDMP(n_basis=N_BASIS).fit(t, x, q) for x, q in zip(xs, qs, strict=True)]
    states = [d.start_state() for d in dmps]

    def fit() -> Any:
        return [PoseDMP(n_basis=N_BASIS).fit(t, x, q) for x, q in zip(xs, qs, strict=True)]

    def rollout() -> Any:
        return [d.rollout() for d in dmps]

    def step() -> Any:
        return [d.step(s, 1e-3) for d, s in zip(dmps, states, strict=True)]

    def reproduce(noisy: bool) -> tuple[float, float, float]:
        rng = np.random.default_rng(1)
        ys = [x + rng.normal(scale=NOISE, size=x.shape) if noisy else x for x in xs]
        trs = [PoseDMP(n_basis=N_BASIS).fit(t, y, q).rollout() for y, q in zip(ys, qs, strict=True)]
        p = np.hstack([tr.positions for tr in trs])
        return (
            rms(p, np.hstack(xs)),
            rms(p, np.hstack(ys)),
            max(angle_rms(tr.quaternions, q) for tr, q in zip(trs, qs, strict=True)),
        )

    return Case("tooluse", "dual pose", fit, rollout, step, reproduce, _cold(fit), _uncached(dmps))


# -- movement_primitives ---------------------------------------------------------------------
def mp_cases(t: np.ndarray, xs: list[np.ndarray], qs: list[np.ndarray]) -> list[Case]:
    from movement_primitives.dmp import DMP, CartesianDMP, DualCartesianDMP

    x, q = xs[0], qs[0]
    kw: dict[str, Any] = {"execution_time": DURATION, "dt": 1e-3, "n_weights_per_dim": N_BASIS}
    y_pose = np.hstack([x, wxyz(q)])
    y_dual = np.hstack([xs[0], wxyz(qs[0]), xs[1], wxyz(qs[1])])

    def make(kind: str, y: np.ndarray) -> Any:
        if kind == "3-D":
            d: Any = DMP(n_dims=3, **kw)
        elif kind == "pose":
            d = CartesianDMP(**kw)
        else:
            d = DualCartesianDMP(**kw)
        d.imitate(t, y)
        d.configure(start_y=y[0], goal_y=y[-1])
        return d

    cases = []
    for kind, y in (("3-D", x), ("pose", y_pose), ("dual pose", y_dual)):
        dmp = make(kind, y)
        dmp.open_loop()
        last = [
            y[0].copy(),
            np.zeros(y.shape[1] - (0 if kind == "3-D" else (1 if kind == "pose" else 2))),
        ]

        def step(dmp: Any = dmp, last: list[np.ndarray] = last) -> Any:
            return dmp.step(last[0], last[1])

        def reproduce(
            noisy: bool, kind: str = kind, y: np.ndarray = y
        ) -> tuple[float, float, float]:
            rng = np.random.default_rng(1)
            yn = y.copy()
            if noisy:
                for off in (0, 7) if kind == "dual pose" else (0,):
                    yn[:, off : off + 3] += rng.normal(scale=NOISE, size=(len(y), 3))
            d = make(kind, yn)
            tt, out = d.open_loop()
            out = resample(tt, out, t)
            pos_cols = [0, 1, 2] if kind != "dual pose" else [0, 1, 2, 7, 8, 9]
            ang = float("nan")
            if kind == "pose":
                ang = angle_rms(xyzw(out[:, 3:7]), q)
            elif kind == "dual pose":
                ang = max(
                    angle_rms(xyzw(out[:, 3:7]), qs[0]), angle_rms(xyzw(out[:, 10:14]), qs[1])
                )
            return (
                rms(out[:, pos_cols], y[:, pos_cols]),
                rms(out[:, pos_cols], yn[:, pos_cols]),
                ang,
            )

        cases.append(
            Case(
                "movement_primitives",
                kind,
                lambda kind=kind, y=y: make(kind, y),
                dmp.open_loop,
                step,
                reproduce,
            )
        )
    return cases


# -- pydmps --------------------------------------------------------------------------------------
def pydmps_case(t: np.ndarray, x: np.ndarray) -> Case:
    import pydmps

    def make(y: np.ndarray) -> Any:
        d = pydmps.DMPs_discrete(n_dmps=3, n_bfs=N_BASIS, dt=1e-3)
        d.imitate_path(y_des=y.T.copy())
        return d

    dmp = make(x)

    def reproduce(noisy: bool) -> tuple[float, float, float]:
        y = x + np.random.default_rng(1).normal(scale=NOISE, size=x.shape) if noisy else x
        out, _, _ = make(y).rollout()
        tt = np.linspace(0.0, DURATION, len(out))
        out = resample(tt, out, t)
        return rms(out, x), rms(out, y), float("nan")

    def step() -> Any:
        return dmp.step()

    return Case("pydmps", "3-D", lambda: make(x), dmp.rollout, step, reproduce)


def main() -> None:
    warnings.filterwarnings("ignore")
    t, x_left = demo_positions(0)
    _, x_right = demo_positions(1)
    q_left, q_right = demo_quaternions(2), demo_quaternions(3)
    xs, qs = [x_left, x_right], [q_left, q_right]

    cases = [ours_3d(t, x_left), ours_pose(t, x_left, q_left), ours_dual(t, xs, qs)]
    try:
        cases += mp_cases(t, xs, qs)
    except ImportError as exc:
        print(f"movement_primitives not installed ({exc}); pip install 'tooluse[bench]'")
    try:
        cases.append(pydmps_case(t, x_left))
    except ImportError as exc:
        print(f"pydmps not installed ({exc}); pip install 'tooluse[bench]'")

    results: dict[tuple[str, str], dict[str, float]] = {}
    nan = (float("nan"), float("nan"))
    for c in cases:
        peer = c.library != "tooluse"
        budget = {"min_time": 0.3, "repeat": 3} if peer else {"min_time": 0.5, "repeat": 9}
        res: dict[str, float] = {}
        res["fit"], res["fit_best"] = time_call(c.fit, **budget)
        res["rollout"], res["rollout_best"] = time_call(c.rollout, **budget)
        res["step"], res["step_best"] = time_call(c.step, min_time=0.2, repeat=7) if c.step else nan
        res["fit_cold"], _ = time_call(c.fit_cold, min_time=0.3, repeat=3) if c.fit_cold else nan
        res["rollout_cold"], _ = (
            time_call(c.rollout_cold, min_time=0.3, repeat=3) if c.rollout_cold else nan
        )
        res["rms"], _, res["ang"] = c.reproduce(False)
        res["rms_noisy_clean"], res["rms_noisy_data"], _ = c.reproduce(True)
        results[(c.library, c.problem)] = res

    def sci(v: float) -> str:
        return "-" if v != v else f"{v:.1e}"

    rows = []
    for (lib, prob), r in results.items():
        rows.append(
            [
                f"{lib} {prob}",
                f"{fmt_time(r['fit'])} ({fmt_time(r['fit_best'])})",
                fmt_time(r["fit_cold"]),
                f"{fmt_time(r['rollout'])} ({fmt_time(r['rollout_best'])})",
                fmt_time(r["rollout_cold"]),
                f"{fmt_time(r['step'])} ({fmt_time(r['step_best'])})",
                sci(r["rms"]),
                sci(r["rms_noisy_clean"]),
                sci(r["rms_noisy_data"]),
                sci(r["ang"]),
            ]
        )
    threads = os.environ.get("OPENBLAS_NUM_THREADS", "default")
    print_table(
        f"DMP engines: {N_SAMPLES}-sample {DURATION:g} s demo, {N_BASIS} basis functions, "
        f"noise {NOISE * 1e3:g} mm, OPENBLAS_NUM_THREADS={threads}; times: median (best batch)",
        [
            "library / problem",
            "fit",
            "fit, cold cache",
            "rollout",
            "rollout, cold",
            "step",
            "RMS clean [m]",
            "RMS noisy: truth",
            "RMS noisy: data",
            "angle RMS [rad]",
        ],
        rows,
    )

    ratio_rows = []
    for (lib, prob), r in results.items():
        if lib == "tooluse":
            continue
        ours = results[("tooluse", prob)]
        ratio_rows.append(
            [
                f"{lib} {prob}",
                f"{r['fit'] / ours['fit']:.0f}x",
                f"{r['rollout'] / ours['rollout']:.0f}x",
                f"{r['rollout'] / ours['rollout_cold']:.0f}x",
                f"{r['step'] / ours['step']:.1f}x" if r["step"] == r["step"] else "-",
            ]
        )
    print_table(
        "How many times slower the peer is than tooluse.dmp",
        ["peer", "fit", "rollout", "rollout vs our cold", "step"],
        ratio_rows,
    )

    checks = []
    for (prob, what), limit in TARGETS.items():
        got = results[("tooluse", prob)][what]
        best = results[("tooluse", prob)][what + "_best"]
        verdict = "ok" if got <= limit else ("ok (best)" if best <= limit else "MISSED")
        checks.append(
            [
                f"{prob} {what}",
                f"{fmt_time(got)} ({fmt_time(best)})",
                f"<= {fmt_time(limit)}",
                verdict,
            ]
        )
    for prob in ("pose", "dual pose"):
        if ("movement_primitives", prob) in results:
            for what in ("fit", "rollout"):
                ratio = (
                    results[("movement_primitives", prob)][what] / results[("tooluse", prob)][what]
                )
                checks.append(
                    [
                        f"{prob} {what} vs movement_primitives",
                        f"{ratio:.0f}x",
                        ">= 30x",
                        "ok" if ratio >= 30 else "MISSED",
                    ]
                )
    r3 = results[("tooluse", "3-D")]
    checks.append(
        [
            "3-D RMS clean",
            f"{r3['rms']:.1e} m",
            "<= 5e-6 m",
            "ok" if r3["rms"] <= 5e-6 else "MISSED",
        ]
    )
    checks.append(
        [
            "3-D RMS, 0.1 mm noise (vs truth)",
            f"{r3['rms_noisy_clean']:.1e} m",
            "<= 1e-4 m",
            "ok" if r3["rms_noisy_clean"] <= 1e-4 else "MISSED",
        ]
    )
    checks.append(
        [
            "3-D RMS, 0.1 mm noise (vs data)",
            f"{r3['rms_noisy_data']:.1e} m",
            "<= 1e-4 m",
            "ok" if r3["rms_noisy_data"] <= 1e-4 else "MISSED",
        ]
    )
    print_table("Targets (issue 2), median (best)", ["target", "measured", "limit", ""], checks)


if __name__ == "__main__":
    main()
