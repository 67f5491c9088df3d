import json

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tooluse.demo import ArmRecording, Demonstration, load_demonstration
from tooluse.errors import DemonstrationError, FileFormatError, SchemaVersionError
from tooluse.frames import Pose
from tooluse.synthetic import synthetic_demo


def small(n: int = 20, **changes) -> Demonstration:
    """A valid demo; ``changes`` replace fields: ``left_positions=...``, ``times=...``."""
    t = np.arange(n) * 0.01
    arms = {}
    for arm in ("left", "right"):
        f = {
            "positions": np.column_stack([np.linspace(0.5, 0.6, n), np.zeros(n), np.ones(n) * .2]),
            "quaternions": np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)),
            "gripper": np.ones(n),
            "gripper_command": np.ones(n),
            "activation": np.arange(n) >= n // 2 if arm == "left" else np.zeros(n, bool),
        }
        for k in list(f):
            if f"{arm}_{k}" in changes:
                f[k] = changes.pop(f"{arm}_{k}")
        arms[arm] = ArmRecording(**f)
    kw = {
        "times": t, "arms": arms, "action_point_positions": [0.7, 0.0, 0.0],
        "action_point_quaternions": [0.0, 0.0, 0.0, 1.0], "tool": "glue-pen",
        "tool_arm": "right",
    }
    kw.update(changes)
    return Demonstration(**kw)


def test_valid_demo_and_views() -> None:
    d = small()
    assert d.n_samples == 20 and d.button_arm == "left"
    assert d.action_point_positions.shape == (20, 3)  # a static pose is broadcast
    assert d.action_point().distance_to(Pose([0.7, 0, 0], [0, 0, 0, 1]))[0] < 1e-12


def bad(n=20):
    return np.ones(n)


@pytest.mark.parametrize(
    ("changes", "pattern"),
    [
        ({"left_positions": np.full((20, 3), np.nan)}, r"left\.positions is nan at sample 0"),
        ({"right_gripper": np.r_[np.ones(5), np.inf, np.ones(14)]},
         r"right\.gripper is inf at sample 5"),
        ({"times": np.r_[np.arange(10), np.arange(9, 19)] * 0.01},
         r"duplicates the previous timestamp at sample 10.*sort the samples"),
        ({"times": np.r_[np.arange(10), [3], np.arange(11, 20)] * 0.01},
         r"goes back from the previous timestamp at sample 10"),
        ({"left_positions": np.zeros((19, 3))}, r"left\.positions must have shape \(20, 3\)"),
        ({"left_activation": np.ones(5, bool)}, r"left\.activation must have shape \(20,\)"),
        ({"times": np.zeros((20, 1))}, r"times must be one-dimensional"),
        ({"right_positions": np.full((20, 3), 550.0)},
         r"right\.positions is 550 at sample 0.*millimetres; convert positions to metres"),
        ({"action_point_positions": [700.0, 0.0, 0.0]}, r"action_point_positions.*millimetres"),
        ({"left_quaternions": np.tile([0.0, 0.0, 0.0, 2.0], (20, 1))},
         r"left\.quaternions at sample 0 has norm 2.*\[x, y, z, w\]"),
        ({"left_activation": np.zeros(20, bool)}, r"no arm is ever activated"),
        ({"action_point_positions": None}, r"action point is missing"),
        ({"left_gripper": np.full(20, 100.0)}, r"divide by 100"),
        ({"tool": "Hammer!"}, r"tool must be a tool name.*got 'Hammer!'"),
        ({"tool": "glue--pen"}, r"tool must be a tool name"),
        ({"tool_arm": "middle"}, r"tool_arm must be one of"),
        ({"times": [0.0]}, r"at least 2 samples"),
    ],
)
def test_each_bad_input_has_its_error(changes, pattern) -> None:
    if "times" in changes and len(np.atleast_1d(changes["times"])) == 1:
        with pytest.raises(DemonstrationError, match=pattern):
            small(1, **changes)
        return
    with pytest.raises(DemonstrationError, match=pattern):
        small(**changes)


def test_errors_are_value_errors() -> None:
    with pytest.raises(ValueError, match="millimetres"):
        small(right_positions=np.full((20, 3), 550.0))


def columns_equal(a: Demonstration, b: Demonstration) -> bool:
    ca, cb = a.to_columns(), b.to_columns()
    return ca.keys() == cb.keys() and all(
        np.array_equal(ca[k], cb[k]) and ca[k].dtype == cb[k].dtype for k in ca
    )


@given(st.sampled_from(["glue-pen", "drill", "tacker"]), st.floats(0.0, 2e-3),
       st.floats(0.0, 0.8), st.integers(0, 2**16))
@settings(max_examples=10)
def test_parquet_round_trip_is_exact(tmp_path_factory, tool, noise, jitter, seed) -> None:
    d = synthetic_demo(tool, noise=noise, jitter=jitter, seed=seed, rate=50.0).demo
    path = tmp_path_factory.mktemp("d") / "demo.parquet"
    d.to_parquet(path)
    back = Demonstration.from_parquet(path)
    assert columns_equal(d, back)
    assert (back.tool, back.tool_arm, back.source, back.metadata) == (
        d.tool, d.tool_arm, d.source, d.metadata)
    # and once more: the second write is byte-stable in content
    back.to_parquet(path)
    assert columns_equal(d, Demonstration.from_parquet(path))


def test_parquet_layout(tmp_path) -> None:
    d = synthetic_demo("tacker").demo
    path = d.to_parquet(tmp_path / "demo.parquet")
    table = pq.read_table(path)
    assert table.num_rows == d.n_samples
    for c in ("time", "left_x", "left_qw", "left_gripper", "left_gripper_command",
              "left_active", "right_x", "action_x", "action_qw"):
        assert c in table.column_names
    header = json.loads(table.schema.metadata[b"tooluse"])
    assert header["kind"] == "demonstration" and header["schema_version"] == 1
    assert header["units"]["position"] == "m" and header["tool_arm"] == "right"


def test_csv_import_and_round_trip(tmp_path) -> None:
    d = synthetic_demo("drill", noise=1e-3, seed=1).demo
    path = d.to_csv(tmp_path / "demo.csv")
    back = load_demonstration(path, tool="drill", tool_arm="right")
    assert columns_equal(d, back)
    assert back.source == "csv:demo.csv"
    # hand-made: no command and no action columns, action point given separately
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    keep = [i for i, c in enumerate(header) if not c.startswith("action_")
            and not c.endswith("_gripper_command")]
    (tmp_path / "hand.csv").write_text("\n".join(
        ",".join(row.split(",")[i] for i in keep) for row in lines) + "\n")
    with pytest.raises(DemonstrationError, match="action point is missing"):
        Demonstration.from_csv(tmp_path / "hand.csv", tool="drill", tool_arm="right")
    ap = Pose([0.7, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0])
    hand = Demonstration.from_csv(tmp_path / "hand.csv", tool="drill", tool_arm="right",
                                  action_point=ap)
    assert np.array_equal(hand.arms["left"].gripper_command, hand.arms["left"].gripper)


def test_bad_files(tmp_path) -> None:
    with pytest.raises(FileFormatError, match="does not exist"):
        Demonstration.from_parquet(tmp_path / "none.parquet")
    junk = tmp_path / "junk.parquet"
    junk.write_bytes(b"PAR1 not really")
    with pytest.raises(FileFormatError, match="truncated"):
        Demonstration.from_parquet(junk)
    plain = tmp_path / "plain.parquet"
    pq.write_table(pa.table({"time": [0.0, 1.0]}), plain)
    with pytest.raises(FileFormatError, match="not a tooluse demonstration file"):
        Demonstration.from_parquet(plain)
    d = small()
    table = pa.table(d.to_columns())
    for header, err in (({"kind": "demonstration", "schema_version": 7}, SchemaVersionError),
                        ({"kind": "plan", "schema_version": 1}, SchemaVersionError)):
        pq.write_table(table.replace_schema_metadata({"tooluse": json.dumps(header)}), plain)
        with pytest.raises(err):
            Demonstration.from_parquet(plain)
    mm = {**d._header(), "units": {"position": "mm"}}
    pq.write_table(table.replace_schema_metadata({"tooluse": json.dumps(mm)}), plain)
    with pytest.raises(DemonstrationError, match="declares position in 'mm'"):
        Demonstration.from_parquet(plain)
    pq.write_table(table.replace_schema_metadata({"tooluse": "{not json"}), plain)
    with pytest.raises(FileFormatError, match="corrupt"):
        Demonstration.from_parquet(plain)
    cols = d.to_columns()
    del cols["left_x"]
    good = json.dumps(d._header())
    pq.write_table(pa.table(cols).replace_schema_metadata({"tooluse": good}), plain)
    with pytest.raises(FileFormatError, match="column 'left_x' is missing"):
        Demonstration.from_parquet(plain)
    txt = tmp_path / "x.csv"
    txt.write_text("a,b\nfoo,bar\n")
    with pytest.raises(FileFormatError):
        Demonstration.from_csv(txt, tool="drill", tool_arm="right")


def test_writes_are_atomic(tmp_path, monkeypatch) -> None:
    d = small()
    path = d.to_parquet(tmp_path / "demo.parquet")
    before = path.read_bytes()

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(pq, "write_table", boom)
    with pytest.raises(OSError, match="disk full"):
        synthetic_demo().demo.to_parquet(path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["demo.parquet"]


def test_per_sample_action_point() -> None:
    n = 20
    ap = np.column_stack([np.full(n, 0.7), np.linspace(0, 0.01, n), np.zeros(n)])
    d = small(action_point_positions=ap)
    assert np.array_equal(d.action_point_positions, ap)
    assert d.action_point(3).position[1] == ap[3, 1]
