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
import platform
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tooluse._atomic import atomic_path
from tooluse.errors import ToolUseError, UnreachableError, ValidationError
from tooluse.experiment.scenarios import RunSpec, run_seed_sequence

#: Stage names, in the order the paper checks them (Sec. IV-A..C).
STAGES: tuple[str, ...] = ("positioned", "pressed", "released", "neutral")
#: Failure reasons the monitor can give (plus "error" for an exception inside a run).
FAILURE_REASONS: tuple[str, ...] = (
    "unreachable",
    "predicted_collision",
    "collision",
    "button_missed",
    "not_positioned",
    "not_released",
    "not_neutral",
    "timeout",
    "tool_dropped",
    "perception",
    "error",
)
#: Per-run perception columns of the results table (None where P is not known: the
#: perception failed, or a synthetic trial).
PERCEPTION_COLUMNS: tuple[str, ...] = (
    "perceived_x", "perceived_y", "perceived_z",
    "perceived_qx", "perceived_qy", "perceived_qz", "perceived_qw",
    "perception_position_error", "perception_orientation_error",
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
    #: runs whose plan and episode are saved (and filmed, if ``video``) into
    #: ``artifact_dir`` by the worker that runs them (timelines, videos)
    artifact_keys: tuple[str, ...] = ()
    artifact_dir: str | None = None
    video: bool = False
    #: the worker also writes a kept run's Rerun recording (its demonstration, plan and
    #: episode) beside its files, when the ``viz`` extra is installed
    rrd: bool = False


@dataclass
class TrialResult:
    """The outcome of one run, as the monitor judged it."""

    success: bool
    stages: dict[str, bool]
    failure_reason: str | None
    details: dict[str, Any] = field(default_factory=dict)
    sim_duration: float = 0.0  #: simulated seconds executed
    trial: str = "sim"  #: which trial function produced it ("sim" or "synthetic")
    #: the P the planner got (None: not known, e.g. perception failed or synthetic trial)
    perceived: Any = None
    #: the true P, against which the perception errors are measured
    true_action_point: Any = None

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
        row.update(dict.fromkeys(PERCEPTION_COLUMNS, None))
        if self.perceived is not None:
            p = self.perceived
            row.update(zip(PERCEPTION_COLUMNS[:3], map(float, p.position), strict=True))
            row.update(zip(PERCEPTION_COLUMNS[3:7], map(float, p.quaternion), strict=True))
            if self.true_action_point is not None:
                dp, dr = p.distance_to(self.true_action_point)
                row["perception_position_error"] = float(dp)
                row["perception_orientation_error"] = float(dr)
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


#: The named executions (:data:`tooluse.sim.executor.EXECUTIONS`, stated here so that the
#: experiment imports no MuJoCo until a simulated run needs it).
EXECUTIONS: tuple[str, ...] = ("aware", "aware-noreplan", "paper")


def executor_overrides(setup: TrialSetup) -> dict[str, Any]:
    """The runs' :class:`~tooluse.sim.executor.ExecutorOptions` overrides
    (``setup.options["executor_options"]``, (name, value) pairs) on top of the named
    execution; the teacher is not affected (the same demonstrations for every override)."""
    return dict(setup.options.get("executor_options", ()))


def _execution(setup: TrialSetup) -> str:
    execution = str(setup.options.get("execution", "aware"))
    if execution not in EXECUTIONS:
        raise ValidationError(f"execution must be one of {list(EXECUTIONS)}, got {execution!r}")
    return execution


def tool_for(name: str, setup: TrialSetup) -> Any:
    """The tool a run names: the experiment's :class:`~tooluse.sim.toolspec.ToolSpec` of it
    (``setup.options["tool_specs"]``), else the name (a built-in tool)."""
    for spec in setup.options.get("tool_specs", ()):
        if spec.name == name:
            return spec
    return name


def teach_demonstration(tool: Any, tool_arm: str, seed: int, execution: str = "aware",
                        teacher: Any = None) -> Any:
    """The teacher's one demonstration at the seen configuration (``tool``: a built-in
    tool's name or a tool spec; ``teacher``: the human teacher's
    :class:`~tooluse.sim.human_teacher.HumanTeacherParams`, None: the scripted teacher)."""
    seen = _seen(tool, tool_arm)
    if teacher is not None:
        human = importlib.import_module("tooluse.sim.human_teacher")
        return human.human_teach(tool, seen, tool_arm=tool_arm, seed=seed, params=teacher,
                                 execution=execution)
    scripted = importlib.import_module("tooluse.sim.teacher")
    return scripted.teach(tool, seen, tool_arm=tool_arm, seed=seed, execution=execution)


def teacher_params(setup: TrialSetup) -> Any:
    """The human teacher's parameters of the experiment (``setup.options["teacher"]``:
    ``{"name": "human", "params": {...}}``), None for the scripted teacher."""
    entry = setup.options.get("teacher")
    if entry is None:
        return None
    human = importlib.import_module("tooluse.sim.human_teacher")
    return human.HumanTeacherParams.from_dict(dict(entry["params"]))


def _teacher_key(setup: TrialSetup) -> str:
    entry = setup.options.get("teacher")
    return "scripted" if entry is None else json.dumps(entry, sort_keys=True)


def _seen(tool: Any, tool_arm: str) -> Any:
    from tooluse.experiment.scenarios import seen_action_point

    return seen_action_point(tool, tool_arm)


def load_demonstration_for(spec: RunSpec, setup: TrialSetup) -> Any:
    execution = _execution(setup)
    key: tuple[Any, ...] = ("demo", spec.tool, spec.tool_arm, setup.demo_dir,
                            setup.teach_seed, execution)
    if setup.options.get("teacher") is not None:
        key = (*key, _teacher_key(setup))
    if key not in _CACHE:
        if setup.demo_dir is not None and demo_path(setup.demo_dir, spec.tool).exists():
            from tooluse.demo import Demonstration

            _CACHE[key] = Demonstration.from_parquet(demo_path(setup.demo_dir, spec.tool))
        elif setup.demo_dir is not None:
            # not a ToolUseError: the experiment stops (nothing is stored for this run)
            # instead of recording a run learned from another demonstration than the rest
            raise FileNotFoundError(
                f"the demonstration {demo_path(setup.demo_dir, spec.tool)} is not there on "
                f"this worker (host {platform.node()!r}); on a cluster put the results "
                "directory on a filesystem every node mounts at the same path, then resume"
            )
        else:
            _CACHE[key] = teach_demonstration(tool_for(spec.tool, setup), spec.tool_arm,
                                              setup.teach_seed, execution,
                                              teacher_params(setup))
    return _CACHE[key]


def n_demos(setup: TrialSetup) -> int:
    """How many demonstrations the models learn from (``setup.options["demos"]``, 1)."""
    from tooluse.sim.teach_many import check_demo_count

    return check_demo_count("demos", setup.options.get("demos", 1))


def load_demonstrations_for(spec: RunSpec, setup: TrialSetup) -> list[Any]:
    """The ``n_demos(setup)`` demonstrations (:mod:`tooluse.sim.teach_many`); the first is
    :func:`load_demonstration_for`'s, the others ``<demo_dir>/<tool>-<k>.parquet`` or taught
    here with the experiment's teach seed of the tool."""
    n = n_demos(setup)
    out = [load_demonstration_for(spec, setup)]
    for k in range(1, n):
        key: tuple[Any, ...] = ("demo", spec.tool, spec.tool_arm, setup.demo_dir,
                                setup.teach_seed, _execution(setup), k)
        if setup.options.get("teacher") is not None:
            key = (*key, _teacher_key(setup))
        if key not in _CACHE:
            many = importlib.import_module("tooluse.sim.teach_many")
            path = None if setup.demo_dir is None else many.demo_file(setup.demo_dir,
                                                                      spec.tool, k)
            if path is not None and path.exists():
                from tooluse.demo import Demonstration

                _CACHE[key] = Demonstration.from_parquet(path)
            else:
                from tooluse.experiment import teach_seed

                _CACHE[key] = many.teach_one(spec.tool, k, tool_arm=spec.tool_arm,
                                             seed=teach_seed(setup.teach_seed, spec.tool),
                                             execution=_execution(setup),
                                             teacher=teacher_params(setup))
        out.append(_CACHE[key])
    return out


def learn_config(setup: TrialSetup) -> str:
    """The learning configuration (``setup.options["learn"]``: ``"default"`` or
    ``"robust"``, :mod:`tooluse.model.robust`)."""
    name = setup.options.get("learn", "default")
    if name not in ("default", "robust"):
        raise ValidationError(f"learn must be 'default' or 'robust', got {name!r}")
    return str(name)


def learn_model(spec: RunSpec, setup: TrialSetup) -> Any:
    n = n_demos(setup)
    config = learn_config(setup)
    key = ("model", spec.tool, spec.tool_arm, spec.method, setup.demo_dir, setup.teach_seed,
           _execution(setup), n, config)
    if key not in _CACHE:
        model_mod = importlib.import_module("tooluse.model")
        demo = load_demonstration_for(spec, setup) if n == 1 else \
            load_demonstrations_for(spec, setup)
        kw = {"robust": True} if config == "robust" else {}
        # the experiment learns from its teacher's demonstration whatever the teacher's own
        # verdict (recorded beside the results: demonstration_verdicts)
        _CACHE[key] = model_mod.ToolUseModel.learn(demo, method=spec.method,
                                                   allow_failed=True, **kw)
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
    """The real run on the simulated Baxter; ``keep`` returns the plan, episode and scene.

    The scene holds the workpiece at the true P (for a moving P: where it ends up); the
    plan is made for the perceived P (true P + marker noise) from the scene's neutral
    poses, with ``duration_scale = tau``; the executor gets the pair's seed.
    """
    executor = importlib.import_module("tooluse.sim.executor")
    monitor = importlib.import_module("tooluse.sim.monitor")
    scene_mod = importlib.import_module("tooluse.sim.scene")

    model = learn_model(spec, setup)
    artifacts = TrialArtifacts()
    true_p = spec.action_point
    final_p = moved(true_p, spec.move) if spec.moving else true_p
    options = _marker_options() if spec.perception == "camera" else None
    scene = scene_mod.build_scene(
        tool_for(spec.tool, setup), tool_arm=spec.tool_arm, action_point=final_p,
        **({} if options is None else {"options": options}),
    )
    artifacts.scene = scene
    extra: dict[str, Any] = {}
    if spec.perception == "camera":
        from tooluse.errors import PerceptionError
        from tooluse.experiment.perception import perceive_run

        # a moving P is seen where it starts: the look happens in a scene holding it there
        look_scene = scene if not spec.moving else scene_mod.build_scene(
            tool_for(spec.tool, setup), tool_arm=spec.tool_arm, action_point=true_p,
            options=options
        )
        look = str(setup.options.get("look", "simulated"))
        try:
            seen = perceive_run(spec, look_scene, look=look)
        except PerceptionError as exc:
            result = _failed("perception", f"{type(exc).__name__}: {exc}")
            result.true_action_point = true_p
            return result, artifacts
        perceived = seen.pose
        extra.update({f"perception_{k}": v for k, v in seen.info.items()})
    else:
        perceived = spec.perceived_action_point()
    starts = {arm: scene.neutral_pose(arm) for arm in ("left", "right")}
    execution = _execution(setup)
    plan_kw = _return_rule_kw(model, execution)
    if spec.moving:
        plan = moving_plan(
            model, perceived, final_p, start_poses=starts, duration_scale=spec.tau, **plan_kw,
        )
    else:
        plan = model.plan(perceived, starts, spec.tau, **plan_kw)
    artifacts.plan = plan
    options = executor.ExecutorOptions.for_execution(execution, **executor_overrides(setup))
    try:  # execute checks reach (and, collision-aware, the whole plan) before moving
        episode = executor.execute(scene, plan, seed=spec.executor_seed(), options=options)
    except UnreachableError as exc:
        outcome = monitor.Outcome.unreachable(str(exc), getattr(exc, "reason", "unreachable"))
        result = _from_outcome(outcome, 0.0, {"message": str(exc), **extra})
        result.perceived, result.true_action_point = perceived, true_p
        return result, artifacts
    if keep:
        artifacts.episode = episode
    check = (episode.metadata.get("execution") or {}).get("plan_check") or {}
    if check.get("transits"):  # replanned (rows of runs without transits stay as they were)
        extra["transits"] = len(check["transits"])
        extra["transit_delay"] = float(sum(tr["delay"] for tr in check["transits"]))
    if check.get("refused_before"):  # accepted only by the wider replanning rules
        extra["refused_before"] = check["refused_before"]
    outcome = monitor.evaluate(episode, scene.tool_spec)
    duration = float(episode.times[-1] - episode.times[0]) if len(episode.times) else 0.0
    result = _from_outcome(outcome, duration, extra)
    result.perceived, result.true_action_point = perceived, true_p
    return result, artifacts


def _return_rule_kw(model: Any, execution: str) -> dict[str, Any]:
    """``plan()``'s return rule for an execution: the base-frame return for the paper's,
    the return that follows the tool otherwise (where the model supports it)."""
    # None: the model's default, which is "follow-tool" for a model that has the retreat's
    # action-frame DMP (every model learned by this version) and "base" for old files
    return {"return_rule": "base" if execution == "paper" else None}


def _marker_options() -> Any:
    """Scene options with the ArUco marker (its PNG in a per-process temp directory)."""
    if ("marker_options",) not in _CACHE:
        import tempfile

        from tooluse.perception import marker_scene_options

        folder = tempfile.mkdtemp(prefix="tooluse-marker-")
        _CACHE[("marker_options",)] = marker_scene_options(directory=folder)
    return _CACHE[("marker_options",)]


def moved(pose: Any, move: tuple[float, float, float]) -> Any:
    """``pose`` translated by ``move`` (base frame)."""
    from tooluse.frames import Pose

    return Pose(pose.position + np.asarray(move, dtype=np.float64), pose.quaternion.copy())


#: Fraction of the tool arm's first motion after which the moved P is perceived.
MOVE_SWITCH_FRACTION = 0.5


def moving_plan(
    model: Any,
    p0: Any,
    p1: Any,
    *,
    start_poses: dict[str, Any],
    duration_scale: float = 1.0,
    switch_fraction: float = MOVE_SWITCH_FRACTION,
    **plan_kw: Any,
) -> Any:
    """A plan for an action point that jumps from ``p0`` to ``p1`` during the tool arm's
    first motion (at ``switch_fraction`` of it), as a tracker update would report it.

    * DMP: the motion's DMP runs online and its goal is switched to the goal for ``p1``
      at the switch (``PoseDMP.step(goal=...)``: the goal is filtered, the motion stays
      smooth); it keeps converging while the tool arm is idle, until the arm's next motion.
    * Sequential MPs: at the switch the primitive is replanned from where the arm is
      commanded to be, to the goal for ``p1``, over the primitive's remaining time (a
      straight line in Cartesian space, or a new joint-space move to the IK solution of
      the new goal: the step is split in two so the executor solves IK anew).

    Every later primitive of either method is the plan for ``p1``.
    """
    from tooluse.baseline import straight_line
    from tooluse.frames import Pose
    from tooluse.plan import Plan, PlanStep

    plan0 = model.plan(p0, start_poses, duration_scale, **plan_kw)
    plan1 = model.plan(p1, start_poses, duration_scale, **plan_kw)
    times = np.asarray(plan0.times)
    if len(times) != len(plan1.times) or not np.allclose(times, plan1.times):
        raise ValidationError("the plans for the two action points have different time bases")
    arm = plan0.tool_arm
    index = next(
        (i for i, st in enumerate(plan0.steps) if st.arm == arm and st.kind == "motion"), None
    )
    if index is None:
        raise ValidationError(f"the plan has no motion of the tool arm {arm!r} to update")
    step = plan0.steps[index]
    t_switch = step.t_start + switch_fraction * (step.t_end - step.t_start)
    arms = {a: _arm_copy(plan1.arms[a]) for a in plan1.arms}
    before = times < t_switch
    for a in arms:
        src = plan0.arms[a]
        for name in ("positions", "quaternions", "linear_velocities", "angular_velocities",
                     "gripper_command"):
            getattr(arms[a], name)[before] = np.asarray(getattr(src, name))[before]
    tool = arms[arm]
    steps = list(plan1.steps)
    seg = model.segments[step.segment_index]
    goal1 = model.goal_for(step.segment_index, p1, start_poses)
    if plan0.method == "dmp":
        goal0 = model.goal_for(step.segment_index, p0, start_poses)
        frame = p0 if seg.plan_frame == "action" else Pose.identity()
        inv = frame.inverse()
        here = plan0.arms[arm].pose(int(np.searchsorted(times, step.t_start)))
        duration = (step.t_end - step.t_start)
        state = seg.dmp.start_state(start=inv @ here, goal=inv @ goal0, duration=duration)
        next_motion = next(
            (st.t_start for st in plan1.steps[index + 1 :] if st.arm == arm
             and st.kind == "motion"),
            float(times[-1]) + 1.0,
        )
        k0 = int(np.searchsorted(times, step.t_start))
        r = frame.rotation
        t_prev = float(times[k0])
        for k in range(k0 + 1, len(times)):
            t = float(times[k])
            if t >= next_motion:
                break
            state = seg.dmp.step(state, t - t_prev, goal=(inv @ goal1) if t >= t_switch
                                 else None)
            t_prev = t
            if t < t_switch:
                continue
            pose = frame @ state.pose
            tool.positions[k] = pose.position
            tool.quaternions[k] = pose.quaternion
            tool.linear_velocities[k] = r.apply(state.velocity)
            tool.angular_velocities[k] = r.apply(state.angular_velocity)
    else:
        k1 = int(np.searchsorted(times, t_switch))
        k_end = int(np.searchsorted(times, step.t_end, side="right"))
        here = plan0.arms[arm].pose(k1)
        t_local = times[k1:k_end] - times[k1]
        if len(t_local) > 1 and t_local[-1] > 0:
            pos, quat, vel, omega = straight_line(here, goal1, t_local)
            tool.positions[k1:k_end] = pos
            tool.quaternions[k1:k_end] = quat
            tool.linear_velocities[k1:k_end] = vel
            tool.angular_velocities[k1:k_end] = omega
        if step.interpolation == "joint":
            first = PlanStep(**{**step.to_dict(), "t_end": float(times[k1])})
            second = PlanStep(**{**step.to_dict(), "t_start": float(times[k1]),
                                 "label": step.label + ".replanned"})
            steps[index : index + 1] = [first, second]
    return Plan(
        times=times, arms=arms, steps=tuple(steps), action_point=p1, tool=plan1.tool,
        tool_arm=arm, method=plan1.method,
        metadata={**dict(plan1.metadata), "moving_action_point": {
            "from": p0.to_dict(), "to": p1.to_dict(), "t_switch": t_switch}},
    )


def _arm_copy(a: Any) -> Any:
    from tooluse.plan import ArmPlan

    return ArmPlan(
        positions=np.array(a.positions, dtype=np.float64),
        quaternions=np.array(a.quaternions, dtype=np.float64),
        linear_velocities=np.array(a.linear_velocities, dtype=np.float64),
        angular_velocities=np.array(a.angular_velocities, dtype=np.float64),
        gripper_command=np.array(a.gripper_command, dtype=np.float64),
    )


def _from_outcome(outcome: Any, duration: float, extra: dict[str, Any]) -> TrialResult:
    details = dict(getattr(outcome, "details", {}) or {})
    message = getattr(outcome, "message", "")
    if message:
        details["message"] = str(message)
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
        keep = spec.key in setup.artifact_keys and setup.artifact_dir is not None
        result, art = run_sim(spec, setup, keep=keep)
        if keep:
            save_artifacts(spec, art, setup)
    except UnreachableError as exc:
        return _failed(str(getattr(exc, "reason", "unreachable")), str(exc))
    except ToolUseError as exc:
        return _failed("error", f"{type(exc).__name__}: {exc}")
    return result


def artifact_paths(artifact_dir: str | os.PathLike[str], spec: RunSpec) -> dict[str, Path]:
    """Where a run's kept plan, episode and video go."""
    stem = spec.key.replace("/", "__")
    base = Path(artifact_dir)
    return {
        "plan": base / f"{stem}.plan.parquet",
        "episode": base / f"{stem}.episode.parquet",
        "video": base / f"run_{spec.tool}.mp4",
        "recording": base / f"recording_{spec.tool}.rrd",
        "recording_notes": base / f"recording_{spec.tool}.notes.json",
    }


def save_artifacts(spec: RunSpec, art: TrialArtifacts, setup: TrialSetup) -> None:
    """Store the plan and episode of a kept run (and its video and Rerun recording when
    asked)."""
    if setup.artifact_dir is None or art.plan is None:
        return
    paths = artifact_paths(setup.artifact_dir, spec)
    paths["plan"].parent.mkdir(parents=True, exist_ok=True)
    art.plan.to_parquet(paths["plan"])
    if art.episode is None:
        return
    art.episode.to_parquet(paths["episode"])
    if setup.video:
        render = importlib.import_module("tooluse.sim.render")
        try:
            render.render_episode(art.scene, art.episode, paths["video"], antialias=False)
        except (ToolUseError, RuntimeError, OSError):
            pass  # the parent notes the missing video
    if setup.rrd:
        save_recording(spec, paths, setup.demo_dir)


#: The experiment's Rerun recordings: head-camera frames without multisampling (half the
#: rendering time; the kept videos are rendered so too).
RECORDING_OPTIONS: dict[str, Any] = {"antialias": False}


def save_recording(spec: RunSpec, paths: Mapping[str, Path], demo_dir: str | None) -> bool:
    """Write the Rerun recording of a kept run (``paths["recording"]``) from its
    demonstration, plan and episode files, with the recording's notes beside it; False
    (nothing written) without the ``viz`` extra or when the recording fails."""
    viz = importlib.import_module("tooluse.viz")
    if not viz.rerun_available() or not paths["episode"].exists():
        return False
    inputs = [p for p in (paths["plan"], paths["episode"]) if p.exists()]
    if demo_dir is not None and demo_path(demo_dir, spec.tool).exists():
        inputs.insert(0, demo_path(demo_dir, spec.tool))
    try:
        report = viz.write_recording(inputs, paths["recording"],
                                     options=viz.ViewOptions(**RECORDING_OPTIONS))
    except (ToolUseError, RuntimeError, OSError):
        return False
    with atomic_path(paths["recording_notes"]) as tmp:
        tmp.write_text(json.dumps(list(report.notes)))
    return True


def _failed(reason: str, message: str) -> TrialResult:
    return TrialResult(
        success=False,
        stages=dict.fromkeys(STAGES, False),
        failure_reason=reason,
        details={"message": message},
        trial="sim",
    )


def goal_reach(
    tool: str, tool_arm: str, pose: Any, setup: TrialSetup
) -> dict[str, tuple[float, float]]:
    """IK error (m, rad) of each motion goal of the demonstration, replayed for P = ``pose``.

    The goals (where each primitive ends: the tool over P, the button arm at the button,
    the arms back at neutral) are the same for every method, so a test on them is
    method-neutral. Keys are the segments' labels.
    """
    ik = importlib.import_module("tooluse.sim.ik")
    probe = RunSpec(protocol="reach", tool=tool, method="sequential-cartesian", config_id="r",
                    position=(0.0, 0.0, 0.0), quaternion=(0.0, 0.0, 0.0, 1.0),
                    tool_arm=tool_arm)
    model = learn_model(probe, setup)
    starts = dict(model.start_poses)
    out: dict[str, tuple[float, float]] = {}
    for seg in model.segments:
        if seg.kind != "motion":
            continue
        pos_err, rot_err = ik.reachability(None, seg.arm, model.goal_for(seg.index, pose, starts))
        out[seg.label] = (float(pos_err), float(rot_err))
    return out


#: Reach tolerances of the method-neutral test (the executor's key-pose limits).
REACH_TOLERANCE = (5e-3, float(np.deg2rad(3.0)))


def goals_reachable(tool: str, tool_arm: str, pose: Any, setup: TrialSetup) -> bool:
    """Whether every motion goal for P = ``pose`` is within :data:`REACH_TOLERANCE`."""
    return all(
        p <= REACH_TOLERANCE[0] and r <= REACH_TOLERANCE[1]
        for p, r in goal_reach(tool, tool_arm, pose, setup).values()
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
    "PERCEPTION_COLUMNS",
    "STAGES",
    "TRIALS",
    "TrialArtifacts",
    "TrialFn",
    "TrialResult",
    "TrialSetup",
    "artifact_paths",
    "demo_path",
    "goal_reach",
    "goals_reachable",
    "run_seed_sequence",
    "run_sim",
    "save_artifacts",
    "sim_available",
    "sim_trial",
    "synthetic_trial",
    "teach_demonstration",
    "teacher_params",
]
