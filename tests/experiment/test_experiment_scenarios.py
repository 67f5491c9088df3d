"""The paper grid, the extended sampling, run keys and seeds."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tooluse.errors import ValidationError
from tooluse.experiment.scenarios import (
    ExtendedDesign,
    RunSpec,
    extended_protocol,
    grid_hull,
    paper_configurations,
    paper_protocol,
    run_seed_sequence,
    sample_configurations,
)
from tooluse.frames import Pose

SEEN = Pose(np.array([0.7, -0.15, -0.05]), np.array([0.0, 0.0, 0.0, 1.0]))


def fixed_seen(tool: str, tool_arm: str) -> Pose:
    return SEEN


def test_paper_grid_is_3_by_4_with_the_seen_point_inside() -> None:
    configs = paper_configurations(SEEN)
    assert len(configs) == 12
    assert [c.config_id for c in configs] == [f"c{i:02d}" for i in range(12)]
    seen = [c for c in configs if c.region == "seen"]
    assert len(seen) == 1
    assert np.allclose(seen[0].pose.position, SEEN.position)
    xs = sorted({round(float(c.pose.position[0]), 6) for c in configs})
    ys = sorted({round(float(c.pose.position[1]), 6) for c in configs})
    assert len(xs) == 3 and len(ys) == 4
    assert np.allclose(np.diff(xs), 0.1) and np.allclose(np.diff(ys), 0.1)
    # the seen point is inside the grid laterally, on its far row (reach, see docs)
    assert ys[0] < SEEN.position[1] < ys[-1]
    assert np.isclose(xs[-1], SEEN.position[0])
    assert seen[0].config_id == "c09"
    assert all(np.isclose(c.pose.position[2], SEEN.position[2]) for c in configs)


def test_left_tool_arm_mirrors_the_grid() -> None:
    right = paper_configurations(SEEN, "right")
    left = paper_configurations(SEEN, "left")
    for a, b in zip(right, left, strict=True):
        assert np.isclose(a.pose.position[1] - SEEN.position[1],
                          -(b.pose.position[1] - SEEN.position[1]))


def test_paper_protocol_has_both_methods_on_every_configuration() -> None:
    specs = paper_protocol(("glue-pen", "drill"), seen=fixed_seen)
    assert len(specs) == 2 * 12 * 2
    assert len({s.key for s in specs}) == len(specs)
    pairs: dict[str, set[str]] = {}
    for s in specs:
        pairs.setdefault(s.pair_key, set()).add(s.method)
    assert all(m == {"sequential-joint", "dmp"} for m in pairs.values())
    reduced = paper_protocol(("tacker",), configs=["c00", "c05"], seen=fixed_seen)
    assert sorted({s.config_id for s in reduced}) == ["c00", "c05"]


def test_both_methods_of_a_pair_share_noise_and_seed() -> None:
    base = dict(protocol="extended", tool="drill", config_id="p001",
                position=(0.7, -0.1, 0.0), quaternion=(0.0, 0.0, 0.0, 1.0),
                condition="noise-5mm-2deg", noise_position_sigma=0.005,
                noise_orientation_sigma=math.radians(2), master_seed=7)
    a = RunSpec(method="dmp", **base)
    b = RunSpec(method="sequential-joint", **base)
    assert a.key != b.key and a.pair_key == b.pair_key
    assert a.executor_seed() == b.executor_seed()
    pa, pb = a.perceived_action_point(), b.perceived_action_point()
    assert np.array_equal(pa.position, pb.position)
    assert np.array_equal(pa.quaternion, pb.quaternion)
    assert not np.allclose(pa.position, a.action_point.position)
    other_seed = RunSpec(method="dmp", **{**base, "master_seed": 8})
    assert other_seed.executor_seed() != a.executor_seed()


def test_noise_levels_scale_one_draw() -> None:
    base = dict(protocol="extended", tool="drill", config_id="p001", method="dmp",
                position=(0.7, -0.1, 0.0), quaternion=(0.0, 0.0, 0.0, 1.0))
    small = RunSpec(condition="n2", noise_position_sigma=0.002, **base)
    large = RunSpec(condition="n5", noise_position_sigma=0.005, **base)
    d_small = small.perceived_action_point().position - small.action_point.position
    d_large = large.perceived_action_point().position - large.action_point.position
    assert np.allclose(d_large, 2.5 * d_small)


@given(st.integers(0, 2**31), st.text(min_size=1, max_size=30))
def test_seed_sequence_is_a_pure_function_of_seed_and_key(seed: int, key: str) -> None:
    a = run_seed_sequence(seed, key).generate_state(4)
    b = run_seed_sequence(seed, key).generate_state(4)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, run_seed_sequence(seed, key + "x").generate_state(4))


@given(st.floats(0.0, 0.01), st.floats(0.0, 0.05))
def test_zero_noise_means_perceived_equals_true(sp: float, sr: float) -> None:
    spec = RunSpec(protocol="p", tool="tacker", method="dmp", config_id="c",
                   position=(0.6, 0.0, 0.0), quaternion=(0.0, 0.0, 0.0, 1.0),
                   noise_position_sigma=0.0, noise_orientation_sigma=0.0)
    p = spec.perceived_action_point()
    assert np.allclose(p.position, spec.action_point.position)
    noisy = RunSpec(**{**spec.__dict__, "noise_position_sigma": sp,
                       "noise_orientation_sigma": sr, "perception": "noise"})
    dp, da = noisy.perceived_action_point().distance_to(noisy.action_point)
    assert dp <= 6 * math.sqrt(3) * sp + 1e-12 and da <= 6 * math.sqrt(3) * sr + 1e-9


def test_row_round_trip() -> None:
    spec = paper_protocol(("drill",), seen=fixed_seen)[5]
    assert RunSpec.from_row(spec.to_row()) == spec


@pytest.mark.parametrize(
    "bad",
    [dict(tool="hammer"), dict(method="magic"), dict(tau=0.0), dict(config_id="a/b"),
     dict(noise_position_sigma=-1.0), dict(tool_arm="middle"), dict(condition="x__y")],
)
def test_bad_specs_are_rejected(bad: dict) -> None:
    kwargs = dict(protocol="p", tool="drill", method="dmp", config_id="c",
                  position=(0.6, 0.0, 0.0), quaternion=(0.0, 0.0, 0.0, 1.0))
    kwargs.update(bad)
    with pytest.raises(ValidationError):
        RunSpec(**kwargs)


def test_sampled_points_are_labelled_by_the_grid_hull() -> None:
    rng = np.random.default_rng(3)
    configs = sample_configurations(SEEN, 200, rng)
    x0, x1, y0, y1 = grid_hull(SEEN)
    regions = {c.region for c in configs}
    assert regions == {"interpolation", "extrapolation"}
    for c in configs:
        x, y = c.pose.position[:2]
        inside = x0 <= x <= x1 and y0 <= y <= y1
        assert c.region == ("interpolation" if inside else "extrapolation")
        assert abs(c.yaw_offset) <= math.radians(30) + 1e-12
        assert x0 - 0.05 <= x <= x1 + 0.05 and y0 - 0.05 <= y <= y1 + 0.05
        assert math.isclose(c.distance_from_seen, math.hypot(x - 0.7, y + 0.15))
        yaw = c.pose.rotation.as_euler("xyz")[2]
        assert math.isclose(yaw, c.yaw_offset, abs_tol=1e-9)


def test_sampling_honours_accept_and_gives_up_clearly() -> None:
    rng = np.random.default_rng(0)
    configs = sample_configurations(SEEN, 10, rng, accept=lambda p: p.position[0] > 0.7)
    assert all(c.pose.position[0] > 0.7 for c in configs)
    with pytest.raises(ValidationError, match="accepted"):
        sample_configurations(SEEN, 3, rng, accept=lambda p: False, max_tries=5)


def test_extended_protocol_structure() -> None:
    design = ExtendedDesign(n_points=6, n_noise_points=5, n_tau_points=2, n_moving_points=3)
    specs = extended_protocol(("glue-pen",), design=design, seen=fixed_seen, master_seed=1)
    conds: dict[str, int] = {}
    for s in specs:
        conds[s.condition] = conds.get(s.condition, 0) + 1
    assert conds == {
        "noise-0mm-0deg": 12, "noise-2mm-1deg": 10, "noise-5mm-2deg": 10,
        "tau-0.5": 4, "tau-2": 4, "moving-3cm": 6,
    }
    moving = [s for s in specs if s.moving]
    assert all(math.isclose(math.hypot(*s.move[:2]), 0.03) for s in moving)
    again = extended_protocol(("glue-pen",), design=design, seen=fixed_seen, master_seed=1)
    assert again == specs
    other = extended_protocol(("glue-pen",), design=design, seen=fixed_seen, master_seed=2)
    assert [s.position for s in other] != [s.position for s in specs]
    no_move = extended_protocol(("glue-pen",), design=design, seen=fixed_seen,
                                moving_supported=False)
    assert not any(s.moving for s in no_move)


def test_default_extended_design_has_at_least_40_points() -> None:
    d = ExtendedDesign()
    assert d.n_points >= 40
    small = d.scaled(10)
    assert small.n_points == 10 and small.n_noise_points == d.n_noise_points // 4
