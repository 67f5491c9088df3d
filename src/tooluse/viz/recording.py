"""Build a Rerun recording from tooluse files and write it (``.rrd``) or serve it."""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from tooluse._atomic import atomic_path
from tooluse.errors import ValidationError
from tooluse.viz._deps import import_rerun
from tooluse.viz.log import LogReport, ViewOptions, log_sources
from tooluse.viz.sources import Source, load_sources

APPLICATION_ID = "tooluse"


def _blueprint(rr: Any, sources: Sequence[Source]) -> Any:
    """3-D view beside the head camera, the signals, the state lanes (segments, monitor)
    and the event log; entity filters name each root (they take ``/**`` only at the end)."""
    rrb = rr.blueprint
    roots = [s.root for s in sources]
    hidden = [f"- {s.root}/head_camera/image/**" for s in sources if s.kind == "episode"]
    right = [
        rrb.TimeSeriesView(origin="/", contents=[f"+ {r}/signals/**" for r in roots],
                           name="signals"),
        rrb.StateTimelineView(origin="/", contents=[c for r in roots for c in (
            f"+ {r}/segments/**", f"+ {r}/monitor/stage")], name="segments and stages"),
        rrb.TextLogView(origin="/", name="events"),
    ]
    cameras = [rrb.Spatial2DView(origin=f"{s.root}/head_camera/image",
                                 name=f"head camera ({s.name})")
               for s in sources if s.kind == "episode"]
    if cameras:
        right.insert(0, rrb.Horizontal(*cameras) if len(cameras) > 1 else cameras[0])
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Spatial3DView(origin="/", contents=["+ /**", *hidden],
                                         name="3-D (Baxter base frame)"),
                       rrb.Vertical(*right), column_shares=[3, 2]),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="expanded", timeline="time"),
    )


def new_recording(sources: Sequence[Source], recording_id: str | None = None) -> tuple[Any, Any]:
    """A fresh (not global) recording stream and the rerun module."""
    rr = import_rerun()
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id)
    rec.set_log_time_enabled(False)  # only our timelines: the file depends on its inputs only
    rec.set_log_tick_enabled(False)
    return rr, rec


def write_recording(
    inputs: Sequence[str | os.PathLike[str] | Source],
    output: str | os.PathLike[str],
    *,
    options: ViewOptions | None = None,
    recording_id: str | None = None,
) -> LogReport:
    """Log ``inputs`` (file paths or loaded :class:`Source` objects) into one ``.rrd``.

    The file is written atomically; the report lists the entity roots and paths logged
    and notes on what was left out (no simulator geometry, no rendering, ...).
    """
    out = Path(output)
    if out.suffix.lower() != ".rrd":
        raise ValidationError(f"recording path {str(out)!r} must end in .rrd")
    sources = _sources(inputs)
    rr, rec = new_recording(sources, recording_id or out.stem)
    with atomic_path(out) as tmp:
        rec.save(str(tmp), default_blueprint=_blueprint(rr, sources))
        try:
            report = log_sources(rr, rec, sources, options)
            rec.flush()
        finally:
            rec.disconnect()
    return report


def serve_recording(
    inputs: Sequence[str | os.PathLike[str] | Source],
    *,
    options: ViewOptions | None = None,
    web_port: int | None = None,
    grpc_port: int | None = None,
    open_browser: bool = True,
    block: bool = True,
) -> tuple[LogReport, str]:
    """Log ``inputs`` and serve them to Rerun's web viewer; blocks until Ctrl-C by default.

    Returns the report and the gRPC URI (connect a native viewer with ``rerun --connect``).
    """
    sources = _sources(inputs)
    rr, rec = new_recording(sources)
    uri = rec.serve_grpc(grpc_port=grpc_port, default_blueprint=_blueprint(rr, sources))
    report = log_sources(rr, rec, sources, options)
    rec.flush()
    rr.serve_web_viewer(web_port=web_port, open_browser=open_browser, connect_to=uri)
    if block:
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            pass
    return report, uri


def _sources(inputs: Sequence[str | os.PathLike[str] | Source]) -> list[Source]:
    if not inputs:
        raise ValidationError("nothing to show; pass demonstration, plan, episode or model files")
    paths = [x for x in inputs if not isinstance(x, Source)]
    loaded = iter(load_sources(paths)) if paths else iter(())
    out = [x if isinstance(x, Source) else next(loaded) for x in inputs]
    roots = [s.root for s in out]
    dup = sorted({r for r in roots if roots.count(r) > 1})
    if dup:
        raise ValidationError(f"two inputs share the entity root(s) {dup}; give them other names")
    return out


__all__ = ["APPLICATION_ID", "new_recording", "serve_recording", "write_recording"]
