"""One run: teach (once per tool), learn, plan for the perceived P, execute, evaluate.

A *trial function* has the signature ``trial(spec: RunSpec, setup: TrialSetup) ->
TrialResult`` and must be a module-level function (it is sent to worker processes). The
runner takes any such function, so the harness is tested on :func:`synthetic_trial`, a
clearly labelled fake whose outcomes are drawn at random and mean nothing about the
methods; :func:`sim_trial` is the real one on the simulated Baxter.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tooluse.errors import ToolUseError, UnreachableError, ValidationError
from tooluse.experiment.scenarios import RunSpec, run_seed_sequence

#: Stage names, in the order the paper checks them (Sec. IV-A..C).
STAGES: tuple[str, ...] = ("positioned", "pressed", "released", "neutral")
#: Failure reasons the monitor can give (plus "error" for an exception inside a run).
FAILURE_REASONS: tuple[str, ...] = (
    "unreachable",
    "collision",
    "button_missed",
    "not_positioned",
    "not_released",
    "not_neutral",
    "timeout",
    "tool_dropped",
    "error",
)


@dataclass(frozen=True)
class TrialSetup:
    """What every run of an experiment shares; picklable, sent once to each worker.

    ``demo_dir`` holds ``<tool>.parquet`` demonstrations taught once by the parent, so
    every worker learns from the very same recording. ``teach_seed`` is used when a worker
    has to teach for itself (no ``demo_dir``).
    """

    demo_dir: str | None = None
    teach_seed: int = 0
    options: dict[str, Any] = field(default_factory=dict)


@dataclass
class TrialResult:
    """The outcome of one run, as the monitor judged it."""

    success: bool
    stages: dict[str, bool]
    failure_reason: str | None
    details: dict[str, Any] = field(default_factory=dict)
    sim_duration: float = 0.0  #: simulated seconds executed
    trial: str = "sim"  #: which trial function produced it ("sim" or "synthetic")

    def __post_init__(self) -> None:
        missing = [s for s in STAGES if s not in self.stages]
        if missing:
            raise ValidationError(
                f"TrialResult.stages must hold {list(STAGES)}, missing {missing}; "
                "pass one bool per stage"
            )

    def to_row(self) -> dict[str, Any]:
        row: dict[str, Any] = {"success": bool(self.success)}
        row.update({f"stage_{s}": bool(self.stages[s]) for s in STAGES})
        row["failure_reason"] = self.failure_reason or ""
        row["first_failed_stage"] = next((s for s in STAGES if not self.stages[s]), "")
        row["details"] = json.dumps(
            {k: _jsonable(v) for k, v in sorted(self.details.items())}, sort_keys=True
        )
        row["sim_duration"] = float(self.sim_duration)
        row["trial"] = self.trial
        return row


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float | int | str | bool) or value is None:
        return value
    return str(value)


TrialFn = Callable[[RunSpec, TrialSetup], TrialResult]


# --------------------------------------------------------------------------- synthetic


def synthetic_trial(spec: RunSpec, setup: TrialSetup) -> TrialResult:
    """A fake trial for testing the harness: random outcomes, no robot, no meaning.

    The draw is a deterministic function of the run's seed and method, so the runner's
    reproducibility, resume and pairing can be tested without the simulator. The success
    probability falls with distance and noise so that plots have something to show; it
    says nothing about either method. Results carry ``trial == "synthetic"`` and every
    report built from them says so.
    """
    words = int.from_bytes(hashlib.sha256(spec.method.encode()).digest()[:4], "little")
    rng = np.random.default_rng([*spec.seed_sequence().generate_state(4), words])
    p_stage = 0.97 - 0.6 * spec.distance_from_seen - 8.0 * spec.noise_position_sigma
    p_stage -= 0.05 * abs(np.log2(spec.tau)) + (0.05 if spec.moving else 0.0)
    p_stage = float(np.clip(p_stage, 0.05, 0.99))
    stages: dict[str, bool] = {}
    ok = True
    for stage in STAGES:
        ok = ok and bool(rng.random() < p_stage)
        stages[stage] = ok
    reasons = {
        "positioned": "not_positioned",
        "pressed": "button_missed",
        "released": "not_released",
        "neutral": "not_neutral",
    }
    failed = next((s for s in STAGES if not stages[s]), None)
    return TrialResult(
        success=failed is None,
        stages=stages,
        failure_reason=None if failed is None else reasons[failed],
        details={"p_stage": p_stage, "draw": float(rng.random())},
        sim_duration=float(10.0 * spec.tau),
        trial="synthetic",
    )


# --------------------------------------------------------------------------- real sim

_CACHE: dict[tuple[Any, ...], Any] = {}


def demo_path(demo_dir: str | os.PathLike[str], tool: str) -> Path:
    return Path(demo_dir) / f"{tool}.parquet"


def teach_demonstration(tool: str, tool_arm: str, seed: int) -> Any:
    """The scripted teacher's one demonstration at the seen configuration."""
    teacher = importlib.import_module("tooluse.sim.teacher")
    seen = _seen(tool, tool_arm)
    return teacher.teach(tool, seen, tool_arm=tool_arm, seed=seed)


def _seen(tool: str, tool_arm: str) -> Any:
    from tooluse.experiment.scenarios import seen_action_point

    return seen_action_point(tool, tool_arm)


def load_demonstration_for(spec: RunSpec, setup: TrialSetup) -> Any:
    key = ("demo", spec.tool, spec.tool_arm, setup.demo_dir, setup.teach_seed)
    if key not in _CACHE:
        if setup.demo_dir is not None and demo_path(setup.demo_dir, spec.tool).exists():
            from tooluse.demo import Demonstration

            _CACHE[key] = Demonstration.from_parquet(demo_path(setup.demo_dir, spec.tool))
        else:
            _CACHE[key] = teach_demonstration(spec.tool, spec.tool_arm, setup.teach_seed)
    return _CACHE[key]


def learn_model(spec: RunSpec, setup: TrialSetup) -> Any:
    key = ("model", spec.tool, spec.tool_arm, spec.method, setup.demo_dir, setup.teach_seed)
    if key not in _CACHE:
        model_mod = importlib.import_module("tooluse.model")
        demo = load_demonstration_for(spec, setup)
        _CACHE[key] = model_mod.ToolUseModel.learn(demo, method=spec.method)
    return _CACHE[key]


@dataclass
class TrialArtifacts:
    """What a run leaves besides its outcome (kept only when asked: timelines, videos)."""

    plan: Any = None
    episode: Any = None
    scene: Any = None


def run_sim(
    spec: RunSpec, setup: TrialSetup, *, keep: bool = False
) -> tuple[TrialResult, TrialArtifacts]:
    """The real run on the simulated Baxter; ``keep`` returns the plan, episode and scene."""
    executor = importlib.import_module("tooluse.sim.executor")
    monitor = importlib.import_module("tooluse.sim.monitor")
    scene_mod = importlib.import_module("tooluse.sim.scene")

    model = learn_model(spec, setup)
    perceived = spec.perceived_action_point()
    artifacts = TrialArtifacts()
    plan = _plan(model, perceived, spec)
    artifacts.plan = plan
    scene = scene_mod.build_scene(spec.tool, tool_arm=spec.tool_arm, action_point=spec.action_point)
    artifacts.scene = scene
    try:
        executor.check_reachable(scene, plan)
    except UnreachableError as exc:
        outcome = monitor.Outcome.unreachable(str(exc))
        return _from_outcome(outcome, 0.0, {"message": str(exc)}), artifacts
    episode = executor.execute(scene, plan, seed=spec.executor_seed())
    if keep:
        artifacts.episode = episode
    outcome = monitor.evaluate(episode)
    duration = float(episode.times[-1] - episode.times[0]) if len(episode.times) else 0.0
    return _from_outcome(outcome, duration, {}), artifacts


def _plan(model: Any, perceived: Any, spec: RunSpec) -> Any:
    if spec.tau != 1.0:
        return model.plan(perceived, tau=spec.tau)
    return model.plan(perceived)


def _from_outcome(outcome: Any, duration: float, extra: dict[str, Any]) -> TrialResult:
    details = dict(getattr(outcome, "details", {}) or {})
    details.update(extra)
    return TrialResult(
        success=bool(outcome.success),
        stages={s: bool(outcome.stages.get(s, False)) for s in STAGES},
        failure_reason=outcome.failure_reason,
        details=details,
        sim_duration=duration,
        trial="sim",
    )


def sim_trial(spec: RunSpec, setup: TrialSetup) -> TrialResult:
    """The real trial. A plan rejected before motion is a failure "unreachable"; any other
    tooluse error inside the run is recorded as failure "error" with its message, so one
    bad configuration never stops an experiment."""
    try:
        result, _ = run_sim(spec, setup)
    except UnreachableError as exc:
        return _failed("unreachable", str(exc))
    except ToolUseError as exc:
        return _failed("error", f"{type(exc).__name__}: {exc}")
    return result


def _failed(reason: str, message: str) -> TrialResult:
    return TrialResult(
        success=False,
        stages=dict.fromkeys(STAGES, False),
        failure_reason=reason,
        details={"message": message},
        trial="sim",
    )


TRIALS: dict[str, TrialFn] = {"sim": sim_trial, "synthetic": synthetic_trial}


def sim_available() -> tuple[bool, str]:
    """Whether the pieces the real trial needs are importable (and, if not, which)."""
    missing = []
    for module in (
        "tooluse.model",
        "tooluse.sim.scene",
        "tooluse.sim.executor",
        "tooluse.sim.teacher",
        "tooluse.sim.monitor",
    ):
        try:
            importlib.import_module(module)
        except ImportError as exc:
            missing.append(f"{module} ({exc})")
    return (not missing, "; ".join(missing))


__all__ = [
    "FAILURE_REASONS",
    "STAGES",
    "TRIALS",
    "TrialArtifacts",
    "TrialFn",
    "TrialResult",
    "TrialSetup",
    "demo_path",
    "run_seed_sequence",
    "run_sim",
    "sim_available",
    "sim_trial",
    "synthetic_trial",
    "teach_demonstration",
]
