"""The human teacher: deterministic draws, every mechanism at its documented rate and size,
simulated demonstrations that pass the monitor and the clearances, the config file."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from tooluse.errors import DemonstrationError, FileFormatError, ValidationError
from tooluse.frames import Pose
from tooluse.segment import runs, segment
from tooluse.sim import human_teacher as ht
from tooluse.sim.human_teacher import (
    INTENDED_LABELS,
    LEVELS,
    PARAMETERS,
    HumanTeacherParams,
    human_script,
    human_script_demonstration,
    human_teach_run,
    intent_of,
    load_teacher_config,
    params_from_mapping,
    preset,
    resolve_teacher_params,
    script_demonstration,
)
from tooluse.sim.scene import neutral_grip_pose
from tooluse.sim.teacher import RATE, seen_action_point

TOOLS = ("glue-pen", "drill", "tacker")
NEUTRAL = {arm: neutral_grip_pose(arm) for arm in ("left", "right")}
#: draws for the rate statistics (script only: ~50 ms each)
N_DRAWS = 150


def _draw(tool: str = "glue-pen", seed: int = 0,
          params: HumanTeacherParams | None = None) -> ht.HumanScript:
    return human_script(tool, seen_action_point(tool), NEUTRAL, seed=seed, params=params)


@pytest.fixture(scope="module")
def draws() -> list[ht.HumanScript]:
    return [_draw(TOOLS[k % 3], seed=k) for k in range(N_DRAWS)]


def _binomial_ok(hits: int, n: int, rate: float) -> bool:
    """``hits`` of ``n`` chances is within 4.5 sigma of ``rate`` (never fails by chance)."""
    sigma = math.sqrt(max(n * rate * (1 - rate), 1e-9))
    return abs(hits - n * rate) <= 4.5 * sigma + 1


def _events(hs: ht.HumanScript, kind: str) -> list[dict]:
    return [e for e in hs.intent.events if e["kind"] == kind]


# ------------------------------------------------------------------ determinism
def test_a_draw_is_deterministic_per_seed_and_differs_between_seeds() -> None:
    a, b, c = _draw(seed=5), _draw(seed=5), _draw(seed=6)
    for arm in ("left", "right"):
        assert np.array_equal(a.script.plan.arms[arm].positions, b.script.plan.arms[arm].positions)
        assert np.array_equal(a.script.activation[arm], b.script.activation[arm])
    assert a.intent.to_dict() == b.intent.to_dict()
    assert a.script.plan.times.shape != c.script.plan.times.shape or not np.array_equal(
        a.script.plan.arms["right"].positions, c.script.plan.arms["right"].positions)


def test_the_script_keeps_the_papers_structure_and_poses(draws: list[ht.HumanScript]) -> None:
    for hs in draws[:30]:
        plan = hs.script.plan
        act = hs.script.activation
        assert not np.any(act["left"] & act["right"])  # one arm at a time
        # every intended key pose is reached: the tool's use pose at the press
        use = hs.script.key_poses["tool_use"]
        during = next(s for s in plan.steps if s.label == "mp1.during")
        k = round(during.t_start * RATE)
        assert np.linalg.norm(plan.arms["right"].positions[k] - use.position) < 0.012
        assert hs.intent.intended_labels == INTENDED_LABELS
        prims = [a for a in hs.intent.activations if a["role"] == "primitive"]
        assert [a["primitive"] for a in prims] == [0, 1, 2]


def test_a_draw_without_corrections_or_double_press_segments_as_intended(
        draws: list[ht.HumanScript]) -> None:
    plain = [hs for hs in draws if hs.intent.corrections == 0 and hs.intent.presses_given == 1]
    assert len(plain) > N_DRAWS // 2
    for hs in plain[:20]:
        labels = [s.label for s in segment(script_demonstration(hs)).segments]
        assert tuple(labels) == INTENDED_LABELS


# ----------------------------------------------------------- rates and sizes
@pytest.mark.parametrize("kind,rate_field", [
    ("submovement", "submovement_rate"), ("pause", "pause_rate"),
    ("detour", "detour_rate"), ("late_on", "late_on_rate"),
    ("correction", "correction_rate"), ("double_press", "double_press_rate"),
])
def test_each_mechanism_happens_at_its_rate(draws: list[ht.HumanScript], kind: str,
                                            rate_field: str) -> None:
    hits = sum(len(_events(hs, kind)) for hs in draws)
    chances = sum(hs.intent.opportunities.get(kind, 0) for hs in draws)
    rate = getattr(preset("typical"), rate_field)
    assert chances > 0
    assert _binomial_ok(hits, chances, rate), (kind, hits, chances, rate)


def test_target_errors_happen_at_their_rate_and_size(draws: list[ht.HumanScript]) -> None:
    p = preset("typical")
    errs = [e for hs in draws for e in hs.intent.events if e["kind"] in ("overshoot",
                                                                          "undershoot")]
    chances = sum(hs.intent.opportunities.get("target_error", 0) for hs in draws)
    assert _binomial_ok(len(errs), chances, p.target_error_rate)
    lo, hi = p.target_error
    for e in errs:
        assert e["size"] <= hi + 1e-12
        if e["kind"] == "overshoot":
            assert e["size"] >= lo - 1e-12
    assert {e["kind"] for e in errs} == {"overshoot", "undershoot"}


def test_an_overshoot_is_followed_by_a_corrective_submovement(
        draws: list[ht.HumanScript]) -> None:
    seen = 0
    for hs in draws:
        steps = hs.script.plan.steps
        for s in steps:
            if s.label.endswith("c") and "/" in s.label:
                main = next(m for m in steps if m.label == s.label[:-1] and m.arm == s.arm)
                assert math.isclose(main.t_end, s.t_start)
                pos = hs.script.plan.arms[s.arm].positions
                a, b = round(main.t_end * RATE), round(s.t_end * RATE)
                gap = np.linalg.norm(pos[a] - pos[b])
                assert 0.003 < gap < 0.03  # the miss (tremor and drift aside)
                seen += 1
    assert seen > 20


def test_sizes_stay_in_their_documented_ranges(draws: list[ht.HumanScript]) -> None:
    p = preset("typical")
    for hs in draws:
        for e in _events(hs, "pause"):
            assert p.pause[0] - 0.011 <= e["duration"] <= p.pause[1] + 0.011
        for e in _events(hs, "detour"):
            assert p.detour[0] - 1e-9 <= e["size"] <= p.detour[1] + 1e-9
        for e in _events(hs, "correction"):
            assert p.correction[0] - 1e-9 <= e["size"] <= p.correction[1] + 1e-9
        for e in _events(hs, "late_on"):
            assert 0 < e["delay"] <= p.late_on[1] + 0.011
        for e in _events(hs, "drift"):
            assert p.drift[0] - 1e-9 <= e["size"] <= p.drift[1] + 1e-9
        for e in _events(hs, "double_press"):
            assert p.double_press_gap[0] - 0.011 <= e["gap"] <= p.double_press_gap[1] + 0.011
        for arm, (d, a) in hs.intent.start_offsets.items():
            assert p.start_offset[0] <= d <= p.start_offset[1]
            assert p.start_rotation[0] <= a <= p.start_rotation[1]
            # the plan starts there
            dist, _ = hs.start_poses[arm].distance_to(NEUTRAL[arm])
            assert math.isclose(dist, d, abs_tol=1e-9)
            assert np.allclose(hs.script.plan.arms[arm].positions[0],
                               hs.start_poses[arm].position, atol=2e-3)
        g_d, g_a = hs.intent.grasp_offset
        assert g_d <= p.grasp_offset[1] and g_a <= p.grasp_rotation[1]
        assert math.isclose(float(np.linalg.norm(hs.grasp_offset.position)), g_d, abs_tol=1e-12)


def test_start_poses_spread_over_the_range(draws: list[ht.HumanScript]) -> None:
    d = np.array([hs.intent.start_offsets["right"][0] for hs in draws])
    a = np.array([hs.intent.start_offsets["right"][1] for hs in draws])
    assert d.max() > 0.04 and a.max() > np.deg2rad(10)


def test_press_hold_and_double_press_timing(draws: list[ht.HumanScript]) -> None:
    p = preset("typical")
    doubles = 0
    for hs in draws:
        plan = hs.script.plan
        grip = plan.arms["left"].gripper_command
        rest = grip[0]
        pressed = [(a, b) for a, b, v in runs(np.abs(grip - rest) > 0.5) if v]
        assert len(pressed) == hs.intent.presses_given
        for a, b in pressed:
            held = (b - a) / RATE
            assert p.press_hold[0] - 0.02 <= held <= p.press_hold[1] + 0.02
        if len(pressed) == 2:
            doubles += 1
            gap = (pressed[1][0] - pressed[0][1]) / RATE
            assert p.double_press_gap[0] - 0.02 <= gap <= p.double_press_gap[1] + 0.02
    assert doubles == sum(hs.intent.presses_given == 2 for hs in draws)


def test_cuff_on_before_or_after_the_motion_and_off_late(draws: list[ht.HumanScript]) -> None:
    p = preset("typical")
    leads = []
    for hs in draws:
        for act in hs.intent.activations:
            if act["role"] != "primitive":
                continue
            lead = act["motion_start"] - act["on"]
            leads.append(lead)
            assert -p.late_on[1] - 0.011 <= lead <= p.cuff_lead[1] + 0.011
            lag = act["off"] - act["motion_end"]
            assert p.cuff_lag[0] - 0.011 <= lag <= p.cuff_lag[1] + 0.011
    leads_a = np.array(leads)
    assert (leads_a < 0).any() and leads_a.max() > 0.8


def test_corrections_are_short_second_activations_of_the_same_arm(
        draws: list[ht.HumanScript]) -> None:
    p = preset("typical")
    found = 0
    for hs in draws:
        acts = list(hs.intent.activations)
        for k, act in enumerate(acts):
            if act["role"] != "correction":
                continue
            found += 1
            before = acts[k - 1]
            assert before["arm"] == act["arm"] and before["primitive"] == act["primitive"]
            assert p.correction_duration[0] - 0.02 <= act["off"] - act["on"] <= (
                p.correction_duration[1] + 0.02)
            # it nudges the pose by the drawn 1-2 cm
            pos = hs.script.plan.arms[act["arm"]].positions
            a, b = round(act["on"] * RATE), round(act["off"] * RATE)
            assert 0.007 < np.linalg.norm(pos[b] - pos[a]) < 0.03
    assert found > 0


def test_durations_vary_about_forty_percent_and_profiles_are_skewed(
        draws: list[ht.HumanScript]) -> None:
    durations, peaks = [], []
    for hs in draws:
        first = next(s for s in hs.script.plan.steps if s.label == "mp1.before/1")
        durations.append(first.t_end - first.t_start)
        v = np.linalg.norm(hs.script.plan.arms["left"].linear_velocities[
            round(first.t_start * RATE):round(first.t_end * RATE) + 1], axis=1)
        if not any(e["kind"] in ("pause", "submovement") and e["arm"] == "left"
                   and first.t_start - 1e-9 <= e["time"] <= first.t_end for e in hs.intent.events):
            peaks.append(np.argmax(v) / max(len(v) - 1, 1))
    d = np.array(durations)
    assert d.max() / d.min() > 1.8  # the same motion in very different times
    assert np.mean(peaks) < 0.48  # the speed peaks before mid-movement (not minimum jerk)


def test_two_submovements_give_two_speed_peaks() -> None:
    person = ht._Person(np.random.default_rng(0), dataclasses.replace(
        preset("typical"), submovement_rate=1.0, level="custom"))
    s, ds, sub = person.time_law(200)
    assert sub is not None and math.isclose(float(s[-1]), 1.0)
    peaks = [k for k in range(1, 199) if ds[k] > ds[k - 1] and ds[k] >= ds[k + 1]]
    assert len(peaks) == 2


def test_detours_bulge_off_the_straight_route_and_never_down(
        draws: list[ht.HumanScript]) -> None:
    checked = 0
    for hs in draws[:60]:
        plan = hs.script.plan
        for e in _events(hs, "detour"):
            st = next(s for s in plan.steps if s.arm == e["arm"]
                      and math.isclose(s.t_start, e["time"]) and s.kind == "motion")
            pos = plan.arms[e["arm"]].positions[round(st.t_start * RATE):
                                                 round(st.t_end * RATE) + 1]
            chord = pos[-1] - pos[0]
            u = chord / np.linalg.norm(chord)
            rel = pos - pos[0]
            off = rel - np.outer(rel @ u, u)
            dist = np.linalg.norm(off, axis=1)
            k = int(np.argmax(dist))
            # the bulge's size (tremor and the drift taken back add a few mm)
            assert abs(dist[k] - e["size"]) < 0.006, (dist[k], e["size"])
            assert off[k][2] > -0.004  # never downwards
            checked += 1
    assert checked > 10


def test_the_tool_never_dips_below_its_use_pose(draws: list[ht.HumanScript]) -> None:
    for hs in draws:
        ap = hs.script.plan.action_point
        use = hs.script.key_poses["tool_use"]
        steps = hs.script.plan.steps
        a = round(next(s for s in steps if s.label == "mp0/2").t_start * RATE)
        b = round(next(s for s in steps if s.label == "mp2/1").t_start * RATE)
        pos = hs.script.plan.arms["right"].positions[a:b]  # from above P until it leaves
        height = (pos - ap.position) @ ap.rotation.apply([0.0, 0.0, 1.0])
        use_h = float((use.position - ap.position) @ ap.rotation.apply([0.0, 0.0, 1.0]))
        assert height.min() > use_h - 0.003  # tremor and drift only


def test_levels_order_the_variability() -> None:
    lo, ty, hi = (preset(level) for level in LEVELS)
    for name in ("submovement_rate", "target_error_rate", "pause_rate", "detour_rate",
                 "late_on_rate", "correction_rate", "double_press_rate"):
        assert getattr(lo, name) <= getattr(ty, name) <= getattr(hi, name)
    assert lo.start_offset[1] <= ty.start_offset[1] <= hi.start_offset[1]
    assert hi.start_rotation[1] <= np.deg2rad(15.0) + 1e-9
    assert hi.grasp_rotation[1] <= np.deg2rad(5.0) + 1e-9
    assert preset("typical") == HumanTeacherParams()


def test_every_parameter_is_documented() -> None:
    names = {f.name for f in dataclasses.fields(HumanTeacherParams)} - {"level"}
    assert names == set(PARAMETERS)
    doc = (Path(__file__).parents[2] / "docs" / "teacher.md").read_text()
    for name in names:
        assert f"`{name}`" in doc, name


# ------------------------------------------------------------ demonstrations
def test_the_script_demonstration_holds_the_intent() -> None:
    demo = human_script_demonstration("drill", seen_action_point("drill"), seed=3)
    assert demo.source == "tooluse.sim.human_teacher.script"
    intent = intent_of(demo)
    assert intent is not None and intent.seed == 3
    assert demo.metadata["human_teacher"]["label"] == "typical"
    assert demo.arms["left"].activation.any()


def test_simulated_demonstrations_pass_the_monitor_and_clearances() -> None:
    for tool in TOOLS:
        r = human_teach_run(tool, seen_action_point(tool), seed=11)
        meta = r.demonstration.metadata
        assert r.outcome.success and meta["monitor"]["success"]
        assert meta["human_clearance"]["kept"]
        assert meta["human_teacher"]["redraws"] == r.redraws
        assert r.demonstration.source == "tooluse.sim.human_teacher"
        # the arms started at the drawn start poses
        for arm in ("left", "right"):
            rec = r.demonstration.arms[arm].positions[0]
            off = np.linalg.norm(rec - r.human.start_poses[arm].position)
            assert off < 0.01  # the settled grasp sags a few mm, as at neutral
            if r.human.intent.start_offsets[arm][0] > 0.02:
                assert off < np.linalg.norm(rec - NEUTRAL[arm].position)
        # the tool is held with the drawn grasp: the tip sits differently in the gripper
        ep = r.episode
        grip = Pose(ep.ee_positions["right"][0], ep.ee_quaternions["right"][0])
        tip = Pose(ep.tip_positions[0], ep.tip_quaternions[0])
        want = r.human.spec.grip_from_tool @ r.human.spec.tool_from_tip
        assert np.linalg.norm((grip.inverse() @ tip).position - want.position) < 0.002


def test_a_failed_draw_is_redrawn_with_the_next_seed(monkeypatch: pytest.MonkeyPatch) -> None:
    real = ht.start_joints
    calls = []

    def first_fails(poses):  # type: ignore[no-untyped-def]
        calls.append(1)
        return None if len(calls) == 1 else real(poses)

    monkeypatch.setattr(ht, "start_joints", first_fails)
    r = human_teach_run("glue-pen", seen_action_point("glue-pen"), seed=40)
    meta = r.demonstration.metadata["human_teacher"]
    assert r.redraws == 1 and meta["redraws"] == 1 and meta["draw_seed"] == 41
    assert "out of reach" in meta["redraw_reasons"][0]


def test_no_correct_draw_within_the_cap_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(ht, "start_joints", lambda poses: None)
    params = dataclasses.replace(preset("low"), max_redraws=2, level="custom")
    with pytest.raises(DemonstrationError, match="in 3 draws") as info:
        human_teach_run("glue-pen", seen_action_point("glue-pen"), seed=0, params=params)
    assert "\n" not in str(info.value)


def test_the_grasp_offset_defaults_to_the_spec_grasp() -> None:
    from tooluse.sim.robot import NEUTRAL_Q
    from tooluse.sim.scene import build_scene

    a = build_scene("tacker")
    b = build_scene("tacker", initial_q=dict(NEUTRAL_Q),
                    grasp_offset=Pose(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0])))
    assert np.array_equal(a._initial_state, b._initial_state)
    assert a.tool_spec.grip_from_tool.position.tolist() == (
        b.tool_spec.grip_from_tool.position.tolist())
    with pytest.raises(ValidationError, match="initial_q"):
        build_scene("tacker", initial_q={"left": np.zeros(3)})


# ------------------------------------------------------------------ the config
def _write(tmp_path: Path, text: str | bytes) -> Path:
    p = tmp_path / "teacher.toml"
    p.write_bytes(text.encode() if isinstance(text, str) else text)
    return p


def test_a_partial_config_overrides_a_preset(tmp_path: Path) -> None:
    p = load_teacher_config(_write(tmp_path, 'level = "high"\npause_rate = 0.5\n'))
    assert p.pause_rate == 0.5 and p.detour == preset("high").detour and p.level == "custom"
    assert p.label().startswith("custom-")
    q = load_teacher_config(_write(tmp_path, "pause = [0.3, 1.2]\n"))
    assert q.pause == (0.3, 1.2) and q.detour_rate == preset("typical").detour_rate
    assert load_teacher_config(_write(tmp_path, 'level = "low"\n')) == preset("low")
    assert resolve_teacher_params() == preset("typical")
    assert resolve_teacher_params("high") == preset("high")


@pytest.mark.parametrize("text,match", [
    ("bogus = 1\n", "unknown key 'bogus'"),
    ("pause_rate = 1.5\n", r"pause_rate must be a number in \[0.0, 1.0\]"),
    ("pause_rate = \"x\"\n", "pause_rate must be a number"),
    ("pause = [2.0, 1.0]\n", r"pause must be \[low, high\]"),
    ("pause = [0.1]\n", "pause must be a pair"),
    ("pause = [true, 1.0]\n", "pause must be a pair"),
    ("max_redraws = 2.5\n", "max_redraws must be an integer"),
    ("max_redraws = 1000\n", "max_redraws must be an integer in"),
    ('level = "extreme"\n', "level must be one of"),
    ("[pause]\nx = 1\n", "pause must be a pair"),
    ("tremor_rms = nan\n", "tremor_rms must be a number"),
    # found by the fuzz suite: an empty tremor band reached the filter design (ValueError)
    ("tremor_band = [1.0, 1.0]\n", "tremor_band must be at least 0.5 Hz wide"),
])
def test_bad_configs_are_one_line_validation_errors(tmp_path: Path, text: str,
                                                    match: str) -> None:
    with pytest.raises(ValidationError, match=match) as info:
        load_teacher_config(_write(tmp_path, text))
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("data,match", [
    (b"pause_rate = \n", "not valid TOML"),
    (b"\xff\xfe\x00bad", "not UTF-8"),
    (b"a = " + b"[" * 5000 + b"]" * 5000 + b"\n", "not valid TOML|unknown key"),
    (b"# " + b"x" * (ht.MAX_CONFIG_BYTES + 10), "bytes, more than"),
])
def test_unreadable_configs_are_file_format_errors(tmp_path: Path, data: bytes,
                                                   match: str) -> None:
    with pytest.raises((FileFormatError, ValidationError), match=match) as info:
        load_teacher_config(_write(tmp_path, data))
    assert "\n" not in str(info.value)


def test_config_paths_and_mixing_options(tmp_path: Path) -> None:
    with pytest.raises(FileFormatError, match="cannot be read"):
        load_teacher_config(tmp_path / "missing.toml")
    with pytest.raises(FileFormatError, match="not a file"):
        load_teacher_config(tmp_path)
    with pytest.raises(ValidationError, match="not both"):
        resolve_teacher_params("high", tmp_path / "x.toml")
    with pytest.raises(ValidationError, match="unknown key"):
        params_from_mapping({1: 2})
    with pytest.raises(ValidationError, match=r"HumanTeacherParams\.pause_rate"):
        HumanTeacherParams(pause_rate=-0.1)
    assert HumanTeacherParams.from_dict(preset("high").to_dict()) == preset("high")


def test_bad_library_arguments() -> None:
    with pytest.raises(ValidationError, match="seed"):
        _draw(seed=-1)
    with pytest.raises(ValidationError, match="params"):
        human_script("glue-pen", seen_action_point("glue-pen"), NEUTRAL,
                     params={"level": "high"})  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="neutral"):
        human_script("glue-pen", seen_action_point("glue-pen"), {"left": NEUTRAL["left"]})
    with pytest.raises(ValidationError, match="level"):
        preset("medium")


def test_several_human_demonstrations_use_their_own_seeds(
        monkeypatch: pytest.MonkeyPatch) -> None:
    from tooluse.sim import teach_many

    calls = []

    def fake(tool, p, *, tool_arm, seed, params, execution):  # type: ignore[no-untyped-def]
        calls.append((seed, tuple(np.round(p.position, 3))))
        demo = human_script_demonstration(tool, p, tool_arm=tool_arm, seed=seed, params=params)
        return demo.with_metadata(monitor={"success": True})

    monkeypatch.setattr(ht, "human_teach", fake)
    demos = teach_many.teach_many("drill", 3, seed=7, teacher=preset("low"))
    assert [c[0] for c in calls] == [7, 1007, 2007]
    assert len({c[1] for c in calls}) == 3  # the series' action points
    assert [intent_of(d).seed for d in demos] == [7, 1007, 2007]  # type: ignore[union-attr]
    assert teach_many.human_demo_seed(7, 2) == 2007
