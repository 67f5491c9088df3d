"""``tooluse view``: recordings that the Rerun SDK reads back, with the documented entities."""

from __future__ import annotations

import re
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

rr = pytest.importorskip("rerun")

from tooluse.cli import app  # noqa: E402
from tooluse.errors import FileFormatError, ValidationError  # noqa: E402
from tooluse.viz import KINDS, detect_kind, write_recording  # noqa: E402

runner = CliRunner()
DOC = Path(__file__).resolve().parents[2] / "docs" / "rerun.md"
KIND_LETTERS = {"D": "demonstration", "P": "plan", "E": "episode", "M": "model"}


def read_back(path: Path) -> tuple[dict[str, set[str]], set[str], list]:
    """Entity path -> archetype names, all timelines, and the chunks (via the SDK's reader)."""
    reader = rr.chunk.RrdReader(path)
    assert len(reader.recordings()) == 1
    entities: dict[str, set[str]] = defaultdict(set)
    timelines: set[str] = set()
    chunks = list(reader.stream())
    for chunk in chunks:
        names = chunk.to_record_batch().schema.names
        entities[chunk.entity_path] |= {n.split(":")[0] for n in names if ":" in n}
        timelines |= set(chunk.timeline_names)
    return entities, timelines, chunks


def documented() -> list[tuple[str, dict[str, bool], set[str]]]:
    """(entity, kind -> required, archetypes) rows of the table in docs/rerun.md."""
    text = DOC.read_text(encoding="utf-8")
    table = text.split("<!-- entities -->")[1].split("<!-- /entities -->")[0]
    rows = []
    for line in table.strip().splitlines()[2:]:
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        entity_cell, kinds_cell, arch_cell = cells[0], cells[1], cells[2]
        kinds = {KIND_LETTERS[k.rstrip("*")]: not k.endswith("*") for k in kinds_cell.split()}
        archetypes = {a.strip() for a in arch_cell.split(",")}
        for entity in re.findall(r"`([^`]+)`", entity_cell):
            rows.append((entity, kinds, archetypes))
    return rows


def expand(entity: str) -> list[str]:
    return [entity.replace("<arm>", arm) for arm in ("left", "right")] if "<arm>" in entity \
        else [entity]


def check_documented(entities: dict[str, set[str]], roots: dict[str, str],
                     optional_present: set[str] = frozenset()) -> None:
    """Every documented entity of each root's kind is there with an allowed archetype,
    and every logged entity (geometry children aside) is documented."""
    rows = documented()
    for kind, root in roots.items():
        for entity, kinds, archetypes in rows:
            if kind not in kinds or "<" in entity.replace("<arm>", ""):
                continue
            for e in expand(entity):
                path = f"{root}/{e}"
                if not kinds[kind] and e not in optional_present:
                    continue
                assert path in entities, f"documented {path} is not in the recording"
                assert entities[path] <= archetypes | {"Points3D"}, (path, entities[path])
        patterns = []
        for entity, kinds, _ in rows:
            if kind in kinds:
                for e in expand(entity):
                    patterns.append(re.escape(e).replace("<part>", "[^/]+")
                                    .replace("<body>", "[^/]+").replace("<geom>", "[^/]+"))
        regex = re.compile(rf"^{re.escape(root)}/({'|'.join(patterns)})$")
        for path in entities:
            if path.startswith(root + "/"):
                assert regex.match(path), f"{path} is logged but not documented"


@pytest.mark.slow
def test_view_of_a_demonstration_a_plan_and_an_episode(sim_files, tmp_path: Path) -> None:
    out = tmp_path / "all.rrd"
    res = runner.invoke(app, ["view", str(sim_files["demo"]), str(sim_files["plan"]),
                              str(sim_files["episode"]), "-o", str(out), "--camera-fps", "1"])
    assert res.exit_code == 0, res.output
    assert "recording written" in res.output
    entities, timelines, chunks = read_back(out)
    assert timelines == {"time", "sample"}
    roots = {"demonstration": "/demonstration/glue-pen", "plan": "/plan/run",
             "episode": "/episode/run"}
    optional = {"segments/step"} if "step indices" in res.output else set()
    check_documented(entities, roots, optional | {"signals/contact_depth", "contacts/log",
                                                  "contacts/bodies", "head_camera",
                                                  "head_camera/image"})
    # the teacher's demonstration has Baxter's joints: the robot is shown for it too
    assert any(p.startswith("/demonstration/glue-pen/robot/") for p in entities)
    assert any(p.startswith("/episode/run/robot/right_") and "Mesh3D" in a
               for p, a in entities.items())
    # the episode's grip frames are the recorded ones, sample by sample
    from tooluse.sim.episode import Episode

    ep = Episode.from_parquet(sim_files["episode"])
    grip = [c for c in chunks if c.entity_path == "/episode/run/right/grip"
            and not c.is_static]
    batch = grip[0].to_record_batch()
    xyz = np.array(batch.column("Transform3D:translation").to_pylist(), dtype=float)[:, 0]
    np.testing.assert_allclose(xyz, ep.ee_positions["right"][: len(xyz)], atol=1e-6)
    times = batch.column("time").cast("int64").to_numpy() * 1e-9
    np.testing.assert_allclose(times, ep.times[: len(times)], atol=1e-9)
    assert batch.column("sample").to_numpy().tolist() == list(range(len(times)))
    # the head-camera frames are JPEGs of the configured size, one per second (--camera-fps 1)
    import imageio.v3 as iio

    frames = [c for c in chunks if c.entity_path == "/episode/run/head_camera/image"
              and "EncodedImage:blob" in c.to_record_batch().schema.names]
    if frames:
        blobs = [b[0] for c in frames
                 for b in c.to_record_batch().column("EncodedImage:blob").to_pylist()]
        assert len(blobs) == int(np.floor(ep.times[-1] - ep.times[0])) + 1
        assert iio.imread(bytes(blobs[0]), extension=".jpeg").shape == (240, 320, 3)
    else:
        assert "no head-camera images" in res.output
    assert len(rr.chunk.RrdReader(out).blueprints()) == 1  # the default layout
    # the episode took the plan's segment labels (same tool and method in the recording)
    assert "/episode/run/segments/step" not in entities
    labels = set()
    for c in chunks:
        if c.entity_path.startswith("/episode/run/segments/") and c.entity_path.endswith(
                ("left", "right")):
            for v in c.to_record_batch().column("StateChange:state").to_pylist():
                labels.update(v)
    assert {"mp0", "mp1.before", "mp1.during", "mp1.after"} <= labels


def test_view_of_a_demonstration_its_model_and_a_plan_for_a_new_p(
        synthetic_files, tmp_path: Path) -> None:
    out = tmp_path / "synthetic.rrd"
    report = write_recording([synthetic_files["demo"], synthetic_files["model"],
                              synthetic_files["plan"]], out, )
    assert set(report.entities) == {"/demonstration/demo", "/model/model", "/plan/new"}
    entities, timelines, _ = read_back(out)
    assert timelines == {"time", "sample"}
    check_documented(entities, {"demonstration": "/demonstration/demo", "model": "/model/model",
                                "plan": "/plan/new"})
    # no joints in a synthetic demonstration: no robot; the tool is the simulator's
    assert not any("/robot/" in p for p in entities)
    assert any(p.startswith("/plan/new/tool/geometry/") for p in entities)


def test_the_same_name_twice_gets_distinct_roots(synthetic_files, tmp_path: Path) -> None:
    out = tmp_path / "two.rrd"
    report = write_recording([synthetic_files["plan"], synthetic_files["plan"]], out,
                             options=_no_geometry())
    assert list(report.entities) == ["/plan/new", "/plan/new_2"]
    entities, _, _ = read_back(out)
    assert "/plan/new_2/left/grip" in entities
    assert not any("/tool/geometry" in p for p in entities)


def test_a_dmp_plan_beside_the_baseline(synthetic_files, tmp_path: Path) -> None:
    """Two plans for the same P' under their own roots, each with its own trails."""
    from tooluse.plan import Plan

    out = tmp_path / "compare.rrd"
    write_recording([synthetic_files["plan"], synthetic_files["baseline"]], out,
                    options=_no_geometry())
    _, _, chunks = read_back(out)
    trails = {}
    for c in chunks:
        if c.entity_path.endswith("/left/trail"):
            pts = c.to_record_batch().column("LineStrips3D:strips").to_pylist()[0][0]
            trails[c.entity_path] = np.asarray(pts, dtype=float)
    assert set(trails) == {"/plan/new/left/trail", "/plan/baseline/left/trail"}
    for path, name in (("/plan/new/left/trail", "plan"), ("/plan/baseline/left/trail",
                                                          "baseline")):
        plan = Plan.from_parquet(synthetic_files[name])
        np.testing.assert_allclose(trails[path], plan.arms["left"].positions, atol=1e-6)
    # the two methods go different ways between the same start and goal
    assert not np.allclose(trails["/plan/new/left/trail"].mean(0),
                           trails["/plan/baseline/left/trail"].mean(0), atol=1e-3)


def _no_geometry():
    from tooluse.viz import ViewOptions

    return ViewOptions(robot=False, geometry=False, camera_fps=0.0)


def test_unknown_files_are_refused_with_what_is_shown(tmp_path: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = tmp_path / "runs.parquet"
    pq.write_table(pa.table({"key": ["a"]}), table)
    text = tmp_path / "notes.txt"
    text.write_text("hello")
    js = tmp_path / "other.json"
    js.write_text('{"kind": "summary"}')
    for path, words in ((table, "no tooluse header"), (text, "suffix '.txt'"),
                        (js, "kind 'summary'"), (tmp_path, "is a directory"),
                        (tmp_path / "missing.parquet", "does not exist")):
        with pytest.raises(FileFormatError, match=re.escape(words)):
            detect_kind(path)
        res = runner.invoke(app, ["view", str(path), "-o", str(tmp_path / "x.rrd")])
        assert res.exit_code != 0
    assert not (tmp_path / "x.rrd").exists()
    assert KINDS == ("demonstration", "plan", "episode", "model")


def test_output_must_be_rrd_and_one_sink_is_chosen(synthetic_files, tmp_path: Path) -> None:
    with pytest.raises(ValidationError, match=r"\.rrd"):
        write_recording([synthetic_files["demo"]], tmp_path / "x.mp4")
    res = runner.invoke(app, ["view", str(synthetic_files["demo"])])
    assert res.exit_code != 0
    res = runner.invoke(app, ["view", str(synthetic_files["demo"]), "--serve", "-o",
                              str(tmp_path / "x.rrd")])
    assert res.exit_code != 0
