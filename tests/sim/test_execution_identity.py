"""The speed work changes how an episode is computed, never what comes out: a digest of
every recorded sample of one episode per execution, frozen from the code before the
optimisations (commit 339ae6d), must come out bit for bit.

Bit for bit holds per machine arithmetic (``tests/frozen_arithmetic.py``): the digests are
stored per machine probe in ``data/execution_digests.json``, each set computed by the
frozen code (339ae6d, with the test of a995b5b) on its machine. A digest changes when a
scene, tool, teacher or margin changes on purpose; then refreeze every set from the new
code (``python tests/sim/test_execution_identity.py --freeze NOTE`` replaces this
machine's set, printing the digests) in the same commit, and say why.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")
pytest.importorskip("mink")

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from frozen_arithmetic import add_set, check_frozen

#: the digest sets: [{"probe", "machine", "frozen_from", "digests": {case: sha256}}]
DIGESTS = Path(__file__).parent / "data" / "execution_digests.json"
#: (tool, tool arm, execution): the episodes whose digests are frozen
CASES = (("drill", "right", "aware-noreplan"), ("drill", "right", "paper"),
         ("glue-pen", "left", "aware-noreplan"))


def case_key(case: tuple[str, str, str]) -> str:
    return "/".join(case)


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


@pytest.mark.parametrize("case", CASES)
def test_an_episode_is_bit_identical_to_the_frozen_one(case: tuple[str, str, str]) -> None:
    sets = json.loads(DIGESTS.read_text())["sets"]
    for s in sets:
        s["digest"] = s["digests"][case_key(case)]
    check_frozen(episode_digest(_episode(*case)), sets, "digest", f"episode {case}")


if __name__ == "__main__":  # print (with --freeze NOTE: store) this machine's digests
    digests = {case_key(case): episode_digest(_episode(*case)) for case in CASES}
    for key, value in digests.items():
        print(key, value)
    if len(sys.argv) > 2 and sys.argv[1] == "--freeze":
        add_set(DIGESTS, "digests", digests, sys.argv[2])
        print(f"stored in {DIGESTS}")
    sys.exit(0)
