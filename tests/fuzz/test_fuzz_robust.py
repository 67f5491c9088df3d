"""Fuzz the robust learning configuration (issue 22): ``learn(robust=...)`` with junk, the
rules' functions on random recordings, robust learning on randomly edited demonstrations,
and the CLI's ``learn --robust`` / ``experiment --learn``: each succeeds with finite output
or fails with a one-line ToolUseError (CLI: exit 2, one line, no file changed)."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np
from fuzz_helpers import (
    assert_cli_contract,
    assert_finite,
    assert_unchanged,
    count,
    fuzz_settings,
    junk,
    library_call,
    mostly,
    run_cli,
    snapshot,
)
from hypothesis import given
from hypothesis import strategies as st

from tooluse.demo import ArmRecording
from tooluse.frames import yaw_pose
from tooluse.model import ToolUseModel
from tooluse.model import robust as R

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "model"))
import human_edits as E

P_NEW = yaw_pose((0.78, 0.05, -0.03), 0.2)


@fuzz_settings(40)
@given(flag=mostly(st.booleans(), junk | st.integers() | st.text(max_size=5)))
def test_learn_robust_argument(demo: Any, flag: Any) -> None:
    count("learn robust flag")
    model, err = library_call(lambda: ToolUseModel.learn(demo, robust=flag))
    if err is None:
        assert isinstance(flag, bool)
        assert model.metadata.get("learn") == ("robust" if flag else None)
        assert_finite("model", model.to_dict())


@fuzz_settings(60)
@given(n=st.integers(2, 400), rate=st.floats(1.0, 2000.0),
       seed=st.integers(0, 2**32 - 1), scale=st.sampled_from([0.0, 1e-4, 1e-2, 0.5, 1.5]))
def test_lowpass_and_rules_on_random_recordings(n: int, rate: float, seed: int,
                                                scale: float) -> None:
    count("robust rules")
    rng = np.random.default_rng(seed)
    times = np.cumsum(rng.uniform(0.5, 1.5, n)) / rate
    pos = np.cumsum(rng.normal(0.0, scale, (n, 3)), axis=0)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    out = R.lowpass(times, pos)
    assert out.shape == pos.shape and np.all(np.isfinite(out))
    rec = ArmRecording(positions=pos, quaternions=q, gripper=np.ones(n),
                       gripper_command=np.ones(n), activation=np.ones(n, dtype=bool))
    lo, hi = R.trim_bounds(rec, times, 0, n - 1)
    assert 0 <= lo <= hi <= n - 1
    cut = R.first_arrival(rec, lo, hi)
    assert cut is None or lo <= cut < hi


_edits = st.one_of(
    st.builds(lambda s: ("cuff_early", {"label": "mp1.before", "seconds": s}),
              st.floats(0.0, 2.0)),
    st.builds(lambda s: ("cuff_late_off", {"label": "mp0", "seconds": s}), st.floats(0.0, 2.0)),
    st.builds(lambda s: ("cuff_late_on", {"label": "mp1.before", "seconds": s}),
              st.floats(0.0, 0.5)),
    st.builds(lambda s, w: ("pause", {"label": "mp0", "seconds": s, "where": w}),
              st.floats(0.0, 1.5), st.floats(0.05, 0.95)),
    st.builds(lambda g: ("two_presses", {"gap": g}), st.floats(0.12, 0.5)),
    st.builds(lambda g, d, x: ("correction_at_rest", {"gap": g, "duration": d,
                                                       "displacement": (0.0, x, 0.0)}),
              st.floats(0.1, 4.0), st.floats(0.3, 2.0), st.floats(-0.08, 0.08)),
    st.builds(lambda d: ("overshoot", {"label": "mp0", "depth": d}), st.floats(0.0, 0.04)),
    st.builds(lambda r, s: ("tremor", {"rms": r, "seed": s}), st.floats(0.0, 4e-3),
              st.integers(0, 100)),
)


@fuzz_settings(20)
@given(edits=st.lists(_edits, min_size=1, max_size=3),
       method=st.sampled_from(["dmp", "sequential-cartesian"]))
def test_robust_learning_on_randomly_edited_demonstrations(demo: Any, edits: Any,
                                                           method: str) -> None:
    count("robust edited demos")
    d = demo
    for name, kw in edits:
        d = getattr(E, name)(d, **kw)
    model, err = library_call(lambda: ToolUseModel.learn(d, method=method, robust=True))
    if err is None:
        assert_finite("model", model.to_dict())
        plan, _ = library_call(lambda: model.plan(P_NEW))
        if plan is not None:
            for arm, a in plan.arms.items():
                assert_finite(f"plan.{arm}", a)


@fuzz_settings(15)
@given(robust=st.booleans(), extra=st.lists(
    st.sampled_from(["--robust", "--no-robust", "--robust=1", "--n-basis", "7", "--strict",
                     "--method", "bogus", "--robust", "x"]), max_size=3))
def test_cli_learn_robust(files: dict[str, Path], tmp_path_factory: Any, robust: bool,
                          extra: list[str]) -> None:
    count("cli learn --robust")
    out = tmp_path_factory.mktemp("robust") / "m.json"
    argv = ["learn", str(files["demo"]), "-o", str(out), *(["--robust"] if robust else []),
            *extra]
    before = snapshot(files["demo"].parent)
    code, stdout, stderr = run_cli(argv)
    assert_cli_contract(argv, code, stderr)
    assert_unchanged(before, snapshot(files["demo"].parent))
    if code == 0:
        flags = [a for a in argv if a in ("--robust", "--no-robust")]
        assert ("(robust)" in stdout) == (bool(flags) and flags[-1] == "--robust")


@fuzz_settings(8)
@given(learn=mostly(st.sampled_from(["robust", "default"]),
                    st.text(max_size=12) | st.sampled_from(["ROBUST", "robust ", "", "-"])))
def test_cli_experiment_learn_option(tmp_path_factory: Any, learn: str) -> None:
    count("cli experiment --learn")
    results = tmp_path_factory.mktemp("exp")
    argv = ["experiment", "--protocol", "paper", "--trial", "synthetic", "--results",
            str(results), "--tools", "glue-pen", "--configs", "c00", "--no-progress",
            "--no-video", "--no-rrd", "--learn", learn]
    code, _, stderr = run_cli(argv)
    assert_cli_contract(argv, code, stderr)
    if learn in ("robust", "default"):
        assert code == 0, stderr
        name = "paper-robust" if learn == "robust" else "paper"
        assert (results / name / "summary.json").exists()
    else:
        assert code == 2 and "learn must be one of" in stderr
