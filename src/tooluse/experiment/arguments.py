"""The arguments of :func:`tooluse.experiment.run_protocol`, checked before any work.

:func:`check_protocol_arguments` takes what a user (or ``tooluse experiment``) hands to
``run_protocol`` and returns it checked and resolved (:class:`ProtocolArguments`), or raises
a one-line :class:`~tooluse.errors.ValidationError` naming the argument, the value seen and
what is allowed -- before anything is taught, simulated or written, so a bad option costs
nothing. The limits:

* ``demos``: 1 to :data:`~tooluse.sim.teach_many.MAX_DEMOS` (50) demonstrations per tool;
* ``workers``: 1 to :data:`MAX_WORKERS` (256); with the ``"process"`` backend also at most
  :data:`WORKERS_PER_CORE` (4) per core of this machine (more processes only contend for the
  cores and the memory: each holds a simulator). None: one per core;
* ``master_seed``: 0 to :data:`MAX_SEED` (a 32-bit seed);
* ``configs``: ids of the protocol (``c00``..``c11``, or ``p000``.. one per point of the
  extended design), none unknown, none twice, not an empty selection;
* ``tools``: built-in tools or those of ``tool_specs``, none twice, not an empty list; two
  tool specs of the same name are refused (neither would silently win);
* ``executor_options``: fields of :class:`~tooluse.sim.executor.ExecutorOptions` in the
  ranges of :data:`~tooluse.sim.executor.OPTION_RANGES`;
* ``design`` (the extended study's :class:`~tooluse.experiment.scenarios.ExtendedDesign`)
  only with the extended protocol; ``ray_address`` only with the ``"ray"`` backend.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tooluse._paths import check_output_path
from tooluse._schema import TOOLS, check_arm, check_tool
from tooluse._validate import as_int, seen
from tooluse.errors import OutputPathError, ValidationError
from tooluse.experiment.scenarios import (
    METHODS,
    ExtendedDesign,
    check_configs,
    check_perception,
)
from tooluse.experiment.trial import EXECUTIONS, TRIALS

PROTOCOLS: tuple[str, ...] = ("paper", "extended")
#: Learning configurations of ``run_protocol(learn=...)`` (:mod:`tooluse.model.robust`).
LEARN_CONFIGS: tuple[str, ...] = ("default", "robust")
TEACHERS: tuple[str, ...] = ("scripted", "human")
#: The baselines a protocol compares the DMP method with.
BASELINES: tuple[str, ...] = tuple(m for m in METHODS if m != "dmp")
BACKENDS: tuple[str, ...] = ("process", "ray")
LOOKS: tuple[str, ...] = ("simulated", "kinematic", "none")
#: Most workers of any backend.
MAX_WORKERS = 256
#: Most local worker processes per core (``backend="process"``).
WORKERS_PER_CORE = 4
#: Largest master seed.
MAX_SEED = 2**32 - 1
#: Longest Ray address (``host:port``, ``auto`` or ``ray://host:port``).
MAX_ADDRESS_CHARS = 512


@dataclass(frozen=True)
class ProtocolArguments:
    """What :func:`~tooluse.experiment.run_protocol` runs, checked and resolved."""

    protocol: str
    out: Path  #: the results folder of this protocol, execution, demos and overrides
    tools: tuple[str, ...]
    tool_specs: Mapping[str, Any]  #: the specs of tools that are not built in, by name
    baseline: str
    tool_arm: str
    master_seed: int
    workers: int | None
    backend: str
    trial: str | Callable[..., Any]
    configs: tuple[str, ...] | None
    design: ExtendedDesign | None
    timelines: bool
    video: bool
    progress: bool
    max_runs: int | None
    ray_address: str | None
    perception: str | None
    look: str
    execution: str
    rrd: bool
    demos: int
    #: the ExecutorOptions overrides, sorted by name, as given
    overrides: tuple[tuple[str, Any], ...]
    learn: str = "default"  #: the learning configuration (:data:`LEARN_CONFIGS`)
    #: the human teacher's parameters (a HumanTeacherParams), None for the scripted teacher
    teacher_params: Any = None


def max_workers(backend: str = "process") -> int:
    """The most workers ``backend`` takes on this machine."""
    if backend == "process":
        return min(MAX_WORKERS, WORKERS_PER_CORE * max(1, os.cpu_count() or 1))
    return MAX_WORKERS


def _flag(name: str, value: object) -> bool:
    if not isinstance(value, bool):
        raise ValidationError(f"{name} must be True or False, got {seen(value)}")
    return value


def _choice(name: str, value: object, allowed: Sequence[str]) -> str:
    if not isinstance(value, str) or value not in allowed:
        raise ValidationError(f"{name} must be one of {list(allowed)}, got {seen(value)}")
    return value


def _names(name: str, value: object) -> list[Any]:
    """``value`` as a list (a sequence that is not a string or a mapping)."""
    if isinstance(value, str | bytes | Mapping) or not isinstance(value, Sequence):
        raise ValidationError(f"{name} must be a list, got {seen(value)}")
    return list(value)


def check_tool_specs(tool_specs: object) -> dict[str, Any]:
    """The tool specs by name: each a :class:`~tooluse.sim.toolspec.ToolSpec` of a tool that
    is not built in; two different specs of one name are refused, identical ones kept once
    (:func:`~tooluse.sim.toolspec.distinct_tool_specs`)."""
    from tooluse.sim.toolspec import distinct_tool_specs

    specs = _names("tool_specs", tool_specs)
    for spec in specs:
        name = getattr(spec, "name", None)
        if not isinstance(name, str) or not hasattr(spec, "grip_from_tool"):
            raise ValidationError(
                f"tool_specs must hold tool specs (tooluse.sim.toolspec.load_tool_spec), got "
                f"{seen(spec)}"
            )
    given: dict[str, Any] = distinct_tool_specs(specs, "tool_specs")
    for name in given:
        if name in TOOLS:
            raise ValidationError(
                f"tool_specs holds a spec named {name!r}, a built-in tool; rename the tool "
                "in its spec file"
            )
    return given


def check_tools(tools: object, given: Mapping[str, Any]) -> tuple[str, ...]:
    chosen = _names("tools", tools)
    if not chosen:
        raise ValidationError(f"tools is empty; name some of {[*TOOLS, *sorted(given)]}")
    out: list[str] = []
    for tool in chosen:
        check_tool("a tool of tools", tool)
        if tool not in TOOLS and tool not in given:
            raise ValidationError(
                f"tools must be among {list(TOOLS)} or the tools of tool_specs "
                f"{sorted(given)}, got {tool!r}; pass a tool spec for it"
            )
        if tool in out:
            raise ValidationError(f"tools names {tool!r} twice; name each tool once")
        out.append(tool)
    return tuple(out)


def check_workers(workers: object, backend: str) -> int | None:
    """None (one per core) or a count in ``[1, max_workers(backend)]``."""
    if workers is None:
        return None
    limit = max_workers(backend)
    why = (f"at most {WORKERS_PER_CORE} per core of this machine's {os.cpu_count() or 1}"
           if backend == "process" and limit < MAX_WORKERS else f"at most {MAX_WORKERS}")
    return as_int("workers", workers, low=1, high=limit,
                  fix=f"{why}; None (--workers 0) takes one per core")


def _results_folder(results_dir: object, name: str) -> Path:
    try:
        text = os.fspath(results_dir)  # type: ignore[call-overload]
    except TypeError as exc:
        raise ValidationError(f"results_dir must be a path (str or os.PathLike), got "
                              f"{seen(results_dir)}") from exc
    root = Path(os.fsdecode(text) if isinstance(text, bytes) else text)
    check_output_path(root / name, what="results folder", folder=True)  # NUL, long names
    if root.exists() and not root.is_dir():
        raise OutputPathError(
            f"results directory {str(root)!r} is a file; pass a folder (it is created if "
            "missing)"
        )
    out = root / name
    if out.exists() and not out.is_dir():
        raise OutputPathError(f"results folder {str(out)!r} is a file; move it away or pass "
                              "another results directory")
    return out


def check_protocol_arguments(
    protocol: object,
    results_dir: object,
    *,
    tools: object,
    baseline: object,
    tool_arm: object,
    master_seed: object,
    workers: object,
    backend: object,
    trial: object,
    configs: object,
    design: object,
    timelines: object,
    video: object,
    progress: object,
    max_runs: object,
    ray_address: object,
    perception: object,
    look: object,
    execution: object,
    tool_specs: object,
    rrd: object,
    demos: object,
    executor_options: object,
    learn: object = "default",
    teacher: object = "scripted",
    teacher_params: object = None,
) -> ProtocolArguments:
    """Every argument of :func:`~tooluse.experiment.run_protocol` checked (see the module
    doc); nothing is taught, run or written here."""
    from tooluse.sim.teach_many import MAX_DEMOS

    protocol = _choice("protocol", protocol, PROTOCOLS)
    flags = {name: _flag(name, value) for name, value in
             (("timelines", timelines), ("video", video), ("progress", progress), ("rrd", rrd))}
    tool_arm = check_arm("tool_arm", tool_arm)  # type: ignore[arg-type]
    given = check_tool_specs(tool_specs)
    chosen = check_tools(tools, given)
    baseline = _choice("baseline", baseline, BASELINES)
    seed = as_int("master_seed", master_seed, low=0, high=MAX_SEED,
                  fix="every run's seed derives from it")
    backend = _choice("backend", backend, BACKENDS)
    n_workers = check_workers(workers, backend)
    if ray_address == "":
        ray_address = None  # as the command line's default: start a local Ray
    if ray_address is not None:
        if backend != "ray":
            raise ValidationError(f"ray_address {seen(ray_address)} is for backend='ray'; "
                                  f"the backend is {backend!r}")
        if (not isinstance(ray_address, str) or not ray_address.strip()
                or len(ray_address) > MAX_ADDRESS_CHARS
                or any(c.isspace() or c == "\0" for c in ray_address)):
            raise ValidationError(
                f"ray_address must be a Ray address such as 'auto' or 'host:6379' (no spaces, "
                f"at most {MAX_ADDRESS_CHARS} characters), got {seen(ray_address)}"
            )
    if not callable(trial):
        trial = _choice("trial", trial, ("auto", *TRIALS))
    if perception is not None:
        if not isinstance(perception, str):
            raise ValidationError(f"perception must be a name or None, got {seen(perception)}")
        check_perception(perception)
    look = _choice("look", look, LOOKS)
    execution = _choice("execution", execution, EXECUTIONS)
    n_demos = as_int("demos", demos, low=1, high=MAX_DEMOS,
                     fix="1 is the paper's setting; a few (3 to 5) cover the points")
    if design is not None:
        if not isinstance(design, ExtendedDesign):
            raise ValidationError(f"design must be a tooluse.experiment.ExtendedDesign or None, "
                                  f"got {seen(design)}")
        if protocol != "extended":
            raise ValidationError(
                f"design (points, nominal-only) is for the extended protocol; the {protocol} "
                "protocol has its fixed configurations"
            )
    picked = check_configs(configs, protocol, design)
    if max_runs is not None:
        max_runs = as_int("max_runs", max_runs, low=0, fix="or None for every run")
    overrides: tuple[tuple[str, Any], ...] = ()
    if executor_options is not None:
        if not isinstance(executor_options, Mapping):
            raise ValidationError(f"executor_options must be a mapping of ExecutorOptions "
                                  f"fields to values, or None, got {seen(executor_options)}")
        for key in executor_options:
            if not isinstance(key, str):
                raise ValidationError(f"executor_options names the field {seen(key)}; names "
                                      "are strings")
        overrides = tuple(sorted(executor_options.items()))
    if overrides:
        from tooluse.sim.executor import ExecutorOptions

        ExecutorOptions.for_execution(execution, **dict(overrides))  # every value's range
    if not isinstance(learn, str) or learn not in LEARN_CONFIGS:
        raise ValidationError(f"learn must be one of {list(LEARN_CONFIGS)}, got "
                              f"{seen(learn)}; 'robust' for demonstrations as people give them")
    teacher = _choice("teacher", teacher, TEACHERS)
    human: Any = None
    if teacher == "human":
        from tooluse.sim.human_teacher import HumanTeacherParams, preset

        human = preset("typical") if teacher_params is None else teacher_params
        if not isinstance(human, HumanTeacherParams):
            raise ValidationError("teacher_params must be a HumanTeacherParams "
                                  f"(tooluse.sim.human_teacher), got {seen(human)}")
    elif teacher_params is not None:
        raise ValidationError("teacher_params are for teacher='human'; the scripted teacher "
                              "has none")
    name = protocol if execution == "aware" else f"{protocol}-{execution}-execution"
    if n_demos > 1:
        name = f"{name}-demos-{n_demos}"
    if learn != "default":
        name = f"{name}-{learn}"
    name += "".join(f"-{k}-{v}" for k, v in overrides)
    if human is not None:
        name = f"{name}-human-{human.label()}"
    out = _results_folder(results_dir, name)
    return ProtocolArguments(
        protocol=protocol, out=out, tools=chosen, tool_specs=given, baseline=baseline,
        tool_arm=tool_arm, master_seed=seed, workers=n_workers, backend=backend, trial=trial,
        configs=picked, design=design, timelines=flags["timelines"], video=flags["video"],
        progress=flags["progress"], max_runs=max_runs,
        ray_address=ray_address if isinstance(ray_address, str) else None,
        perception=perception, look=look, execution=execution, rrd=flags["rrd"],
        demos=n_demos, overrides=overrides, learn=learn, teacher_params=human,
    )


__all__ = [
    "BACKENDS",
    "BASELINES",
    "LEARN_CONFIGS",
    "LOOKS",
    "MAX_SEED",
    "MAX_WORKERS",
    "PROTOCOLS",
    "WORKERS_PER_CORE",
    "ProtocolArguments",
    "check_protocol_arguments",
    "check_tool_specs",
    "check_tools",
    "check_workers",
    "max_workers",
]
