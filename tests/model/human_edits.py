"""Edits that turn a scripted demonstration into one a person might give (test helpers).

Each function takes a :class:`~tooluse.demo.Demonstration` (the scripted teacher's or a
synthetic one) and returns an edited copy: the cuff pressed early or released late (the
arm still while active), two presses where one was meant, a correction activation at the
rest pose, an overshoot below the target corrected back, a pause mid-motion, tremor.
They work on the recorded signals only (no simulation), so what they make is what the
learning sees; joint states, when the demonstration has them, are stretched along.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
from scipy.signal import butter, sosfiltfilt

from tooluse.demo import ArmRecording, Demonstration
from tooluse.segment import Segment, segment

ARMS = ("left", "right")


def _dt(demo: Demonstration) -> float:
    return float(np.median(np.diff(demo.times)))


def _rebuild(demo: Demonstration, idx: np.ndarray, times: np.ndarray | None = None,
             **per_arm: dict[str, Any]) -> Demonstration:
    """``demo`` resampled at sample indices ``idx`` (repeats make still samples), on a
    uniform time base (``times``: given), with per-arm field overrides."""
    n = len(idx)
    t = demo.times[0] + _dt(demo) * np.arange(n) if times is None else times
    arms = {}
    for arm in ARMS:
        rec = demo.arms[arm]
        fields = {"positions": rec.positions[idx], "quaternions": rec.quaternions[idx],
                  "gripper": rec.gripper[idx], "gripper_command": rec.gripper_command[idx],
                  "activation": rec.activation[idx]}
        fields.update(per_arm.get(arm, {}))
        arms[arm] = ArmRecording(**fields)
    ap_p = demo.action_point_positions[idx] if demo.action_point_positions.ndim == 2 else \
        demo.action_point_positions
    ap_q = demo.action_point_quaternions[idx] if demo.action_point_quaternions.ndim == 2 else \
        demo.action_point_quaternions
    joints = None if demo.joint_positions is None else demo.joint_positions[idx]
    return replace(demo, times=t, arms=arms, action_point_positions=ap_p,
                   action_point_quaternions=ap_q, joint_positions=joints)


def segments_of(demo: Demonstration) -> list[Segment]:
    return list(segment(demo).segments)


def find(demo: Demonstration, label: str) -> Segment:
    return next(s for s in segments_of(demo) if s.label == label)


def insert_still(demo: Demonstration, at: int, seconds: float,
                 active: dict[str, bool] | None = None) -> Demonstration:
    """``seconds`` of still samples (copies of sample ``at``) inserted before sample ``at``;
    ``active``: the arms' activation during them (default: as at ``at``)."""
    k = round(seconds / _dt(demo))
    idx = np.concatenate([np.arange(at), np.full(k, at), np.arange(at, demo.n_samples)])
    out = _rebuild(demo, idx)
    if active:
        arms = dict(out.arms)
        for arm, on in active.items():
            act = out.arms[arm].activation.copy()
            act[at:at + k] = on
            arms[arm] = replace(out.arms[arm], activation=act)
        out = replace(out, arms=arms)
    return out


def cuff_early(demo: Demonstration, label: str, seconds: float = 1.0) -> Demonstration:
    """The cuff of ``label``'s arm pressed ``seconds`` before the arm starts moving."""
    s = find(demo, label)
    return insert_still(demo, s.start_index, seconds, {s.arm: True})


def cuff_late_off(demo: Demonstration, label: str, seconds: float = 1.0) -> Demonstration:
    """The cuff released ``seconds`` after the arm stopped at the end of ``label``."""
    s = find(demo, label)
    return insert_still(demo, s.end_index, seconds, {s.arm: True})


def cuff_late_on(demo: Demonstration, label: str, seconds: float = 0.3) -> Demonstration:
    """The cuff pressed ``seconds`` after the arm started ``label`` (its start unrecorded
    as active)."""
    s = find(demo, label)
    k = round(seconds / _dt(demo))
    act = demo.arms[s.arm].activation.copy()
    act[s.start_index:s.start_index + k] = False
    return replace(demo, arms={**demo.arms, s.arm: replace(demo.arms[s.arm], activation=act)})


def pause(demo: Demonstration, label: str, seconds: float = 0.8,
          where: float = 0.5) -> Demonstration:
    """A pause of ``seconds`` at fraction ``where`` of the motion ``label``."""
    s = find(demo, label)
    at = s.start_index + int(where * (s.end_index - s.start_index))
    return insert_still(demo, at, seconds)


def two_presses(demo: Demonstration, gap: float = 0.2, hold: float = 0.6) -> Demonstration:
    """The button pressed twice where once was meant: the gripper closes, opens for
    ``gap`` s, closes again (the first press hold stretched to ``2 hold + gap`` first)."""
    s = next(x for x in segments_of(demo) if x.phase == "during")
    dt = _dt(demo)
    mid = (s.start_index + s.end_index) // 2
    total = 2 * hold + gap
    extra = max(total - (s.end_index - s.start_index) * dt, 0.0)
    out = insert_still(demo, mid, extra)
    a = s.start_index + round(hold / dt)
    b = a + round(gap / dt)
    rec = out.arms[s.arm]
    released_cmd = float(demo.arms[s.arm].gripper_command[s.start_index - 1])
    released_meas = float(demo.arms[s.arm].gripper[s.start_index - 1])
    cmd, meas = rec.gripper_command.copy(), rec.gripper.copy()
    cmd[a:b] = released_cmd
    meas[a:b] = released_meas
    return replace(out, arms={**out.arms, s.arm: replace(rec, gripper_command=cmd,
                                                         gripper=meas)})


def _min_jerk(u: np.ndarray) -> np.ndarray:
    return u ** 3 * (10 - 15 * u + 6 * u * u)


def insert_correction(demo: Demonstration, arm: str, at: int, gap: float = 1.0,
                      duration: float = 1.0,
                      displacement: tuple[float, float, float] = (0.0, 0.015, 0.01),
                      ) -> Demonstration:
    """A correction activation inserted before sample ``at``: ``gap`` s idle (both arms
    inactive, still), then ``duration`` s with ``arm`` active, nudging its hand by
    ``displacement`` (m, base frame; a minimum-jerk move, still 0.2 s at both its ends);
    from there on the arm's hand stays displaced by it."""
    dt = _dt(demo)
    n_gap, n_act = (round(x / dt) for x in (gap, duration))
    k = n_gap + n_act
    idx = np.concatenate([np.arange(at), np.full(k, at - 1), np.arange(at, demo.n_samples)])
    out = _rebuild(demo, idx)
    d = np.asarray(displacement)
    arms = {}
    for name in ARMS:
        rec = out.arms[name]
        act = rec.activation.copy()
        act[at:at + k] = False
        fields: dict[str, Any] = {}
        if name == arm:
            act[at + n_gap:at + k] = True
            pos = rec.positions.copy()
            still = round(0.2 / dt)
            n_move = max(n_act - 2 * still, 2)
            lo = at + n_gap + still
            pos[lo:lo + n_move] += _min_jerk(np.linspace(0.0, 1.0, n_move))[:, None] * d
            pos[lo + n_move:] += d
            fields["positions"] = pos
        arms[name] = replace(rec, activation=act, **fields)
    return replace(out, arms=arms)


def correction_at_rest(demo: Demonstration, arm: str | None = None, gap: float = 1.0,
                       duration: float = 1.0, displacement: tuple[float, float, float] = (
                           0.0, 0.015, 0.01)) -> Demonstration:
    """After ``arm``'s last activation (default the button arm, which ended at its rest
    pose), a correction activation (:func:`insert_correction`); the recording's idle
    end follows it."""
    arm = arm or demo.button_arm
    last = int(np.flatnonzero(demo.arms[arm].activation)[-1])
    return insert_correction(demo, arm, last + 1, gap, duration, displacement)


def overshoot(demo: Demonstration, label: str, depth: float = 0.015,
              direction: tuple[float, float, float] = (0.0, 0.0, -1.0),
              share: float = 0.35) -> Demonstration:
    """The motion ``label`` reaches its goal early (after ``1 - share`` of its duration),
    overshoots ``depth`` m along ``direction`` (base frame) and comes back (the last
    ``share`` of the motion), every other sample unchanged."""
    s = find(demo, label)
    rec = demo.arms[s.arm]
    lo, hi = s.start_index, s.end_index
    n = hi - lo
    k = int((1 - share) * n)
    src = lo + np.minimum(np.round(np.arange(n + 1) * n / k).astype(int), n)
    pos, quat = rec.positions.copy(), rec.quaternions.copy()
    pos[lo:hi + 1] = rec.positions[src]
    quat[lo:hi + 1] = rec.quaternions[src]
    u = np.clip((np.arange(n + 1) - k) / max(n - k, 1), 0.0, 1.0)
    bump = np.sin(np.pi * u) ** 2
    d = np.asarray(direction) / np.linalg.norm(direction)
    pos[lo:hi + 1] += depth * bump[:, None] * d
    return replace(demo, arms={**demo.arms, s.arm: replace(rec, positions=pos,
                                                           quaternions=quat)})


def tremor(demo: Demonstration, rms: float = 1e-3, band: tuple[float, float] = (6.0, 12.0),
           seed: int = 0) -> Demonstration:
    """Physiological tremor: band-limited (``band`` Hz) noise of 3-D RMS ``rms`` m added
    to both hands' positions over the whole recording."""
    rng = np.random.default_rng(seed)
    fs = 1.0 / _dt(demo)
    sos = butter(4, band, btype="bandpass", fs=fs, output="sos")
    arms = {}
    for arm in ARMS:
        rec = demo.arms[arm]
        noise = sosfiltfilt(sos, rng.normal(size=(demo.n_samples, 3)), axis=0)
        noise *= rms / np.sqrt(np.mean(np.sum(noise ** 2, axis=1)))
        arms[arm] = replace(rec, positions=rec.positions + noise)
    return replace(demo, arms=arms)


def start_away(demo: Demonstration, offset: tuple[float, float, float] = (0.05, -0.04, 0.03)
               ) -> Demonstration:
    """Each arm starts ``offset`` (m) away from where it ends: the hand is moved by
    ``offset`` until its first motion begins and then blended back (minimum jerk) over
    that motion, so the first motion starts away from the rest pose and the last one still
    ends at it (a person who starts a demonstration off the rest pose)."""
    segs = segments_of(demo)
    n = len(demo.times)
    arms = {}
    for arm in ARMS:
        first = next((s for s in segs if s.arm == arm and s.kind == "motion"), None)
        if first is None:
            continue
        i0, i1 = first.start_index, first.end_index
        w = np.zeros(n)
        w[:i0] = 1.0
        w[i0:i1 + 1] = 1.0 - _min_jerk(np.linspace(0.0, 1.0, i1 + 1 - i0))
        arms[arm] = {"positions": demo.arms[arm].positions + w[:, None] * np.asarray(offset)}
    return _rebuild(demo, np.arange(n), times=demo.times, **arms)
