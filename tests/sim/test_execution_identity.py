"""The speed work changes how an episode is computed, never what comes out: a digest of
every recorded sample of one episode per execution, frozen from the code before the
optimisations (commit 339ae6d), must come out bit for bit.

A digest changes when a scene, tool, teacher or margin changes on purpose; then refreeze
it (``python tests/sim/test_execution_identity.py`` prints the new values) in the same
commit, and say why.
"""

from __future__ import annotations

import hashlib
import json
import sys

import numpy as np
import pytest

pytest.importorskip("mujoco")
pytest.importorskip("mink")

#: (tool, tool arm, execution) -> sha256 of the episode's samples, collisions and metadata.
FROZEN = {
    ("drill", "right", "aware-noreplan"):
        "3bfb1bd0a7f24dfeb84d8739ede4040a7695be7a9515fc48010378cc5f8bca2c",
    ("drill", "right", "paper"):
        "3466fdc6f5528d198d490394f8b2e6e657c9aa9f1ae688134b54e937d2335a84",
    ("glue-pen", "left", "aware-noreplan"):
        "5e4b54234fd853831f75923d235975eb34392c00e2f6e1e9bcdf3dfbd3439fc6",
}


def episode_digest(episode) -> str:  # type: ignore[no-untyped-def]
    """sha256 over the bytes of every array, the collisions and the metadata."""
    h = hashlib.sha256()

    def add(name: str, value) -> None:  # type: ignore[no-untyped-def]
        arr = np.ascontiguousarray(value)
        h.update(f"{name}:{arr.dtype.str}:{arr.shape}".encode())
        h.update(arr.tobytes())

    for name in ("times", "button_travel", "tip_positions", "tip_quaternions", "tool_slip",
                 "step_index"):
        add(name, getattr(episode, name))
    for name in ("ee_positions", "ee_quaternions", "joint_positions", "gripper_opening",
                 "gripper_command", "target_positions", "target_quaternions"):
        for arm in ("left", "right"):
            add(f"{name}/{arm}", getattr(episode, name)[arm])
    h.update(json.dumps([c.to_dict() for c in episode.collisions]).encode())
    h.update(json.dumps(episode.metadata, sort_keys=True, default=repr).encode())
    h.update(repr(bool(episode.timed_out)).encode())
    return h.hexdigest()


def _episode(tool: str, tool_arm: str, execution: str):  # type: ignore[no-untyped-def]
    from tooluse.sim import teacher
    from tooluse.sim.executor import ExecutorOptions, execute
    from tooluse.sim.scene import build_scene

    scene = build_scene(tool, tool_arm)
    neutral = {arm: scene.neutral_pose(arm) for arm in ("left", "right")}
    plan = teacher.teaching_script(tool, scene.action_point, neutral, tool_arm=tool_arm,
                                   seed=0).plan
    return execute(scene, plan, seed=3, options=ExecutorOptions.for_execution(execution))


@pytest.mark.parametrize("case", sorted(FROZEN))
def test_an_episode_is_bit_identical_to_the_frozen_one(case: tuple[str, str, str]) -> None:
    assert episode_digest(_episode(*case)) == FROZEN[case]


if __name__ == "__main__":  # print the digests of the code as it is
    for case in sorted(FROZEN):
        print(case, episode_digest(_episode(*case)))
    sys.exit(0)
