"""Build a Rerun recording from tooluse files and write it (``.rrd``) or serve it."""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from tooluse._atomic import atomic_path
from tooluse._paths import check_output_path
from tooluse._validate import as_int, check_instance, seen
from tooluse.errors import ValidationError
from tooluse.viz._deps import import_rerun
from tooluse.viz.log import LogReport, ViewOptions, check_camera_frames, log_sources
from tooluse.viz.sources import Source, check_source, load_sources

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


def _save(rr: Any, rec: Any, path: Path, blueprint: Any) -> Any:
    """Stream ``rec`` to ``path`` with ``blueprint`` as its default layout; returns the
    blueprint stream to close after the recording (or None).

    ``RecordingStream.save(default_blueprint=...)`` makes a blueprint stream whose memory
    sink refers back to it, so the SDK never drops it: its two threads stay for the life
    of the process. Here the blueprint stream is made the same way, kept, and disconnected
    after the save (see :func:`_release`); an SDK without these pieces gets the public call.
    """
    from rerun import recording_stream as rs

    bindings = getattr(rs, "bindings", None)
    make = getattr(bindings, "new_blueprint", None)
    save = getattr(bindings, "save", None)
    from_native = getattr(rr.RecordingStream, "_from_native", None)
    log_to = getattr(blueprint, "_log_to_stream", None)
    if make is None or save is None or from_native is None or log_to is None:
        rec.save(str(path), default_blueprint=blueprint)
        return None
    stream = from_native(make(application_id=APPLICATION_ID, make_default=False,
                              make_thread_default=False, default_enabled=True))
    try:
        stream.set_time("blueprint", sequence=0)
        log_to(stream)
        storage = stream.memory_recording().storage
        save(path=str(path), default_blueprint=storage, recording=rec.to_native(),
             write_footer=True)
    except BaseException:
        stream.disconnect()
        raise
    return stream


def _close(streams: list[Any]) -> None:
    """Flush the recording (``streams[0]``; the file is complete after this) and
    disconnect every stream; the list is emptied (the caller drops its own names too)."""
    try:
        streams[0].flush()
    finally:
        for stream in streams:
            stream.disconnect()
        streams.clear()


def _sweep() -> None:
    """Let the SDK drop the threads of the recordings closed here: the Python handles are
    collected (their ``__del__`` hands the streams back to the SDK) and the SDK's registry
    of recordings is swept; the global recording, if any, is kept."""
    from rerun import recording_stream as rs

    bindings = getattr(rs, "bindings", None)
    cleanup = getattr(bindings, "flush_and_cleanup_orphaned_recordings", None)
    get_global = getattr(bindings, "get_global_data_recording", None)
    set_global = getattr(bindings, "set_global_data_recording", None)
    if cleanup is None or get_global is None or set_global is None:
        return
    import gc

    gc.collect()
    keep = get_global()  # the sweep clears the global recording: put it back
    try:
        cleanup()
    finally:
        if keep is not None:
            set_global(keep)


def write_recording(
    inputs: Sequence[str | os.PathLike[str] | Source],
    output: str | os.PathLike[str],
    *,
    options: ViewOptions | None = None,
    recording_id: str | None = None,
) -> LogReport:
    """Log ``inputs`` (file paths or loaded :class:`Source` objects) into one ``.rrd``.

    ``output`` is checked first (``.rrd``, not one of the inputs, the usual output-path rules)
    and written atomically; the report lists the entity roots and paths logged and notes on
    what was left out (no simulator geometry, no rendering, ...).
    """
    paths = _input_paths(inputs)
    out = check_output_path(output, what="recording path", inputs=paths, suffixes=[".rrd"])
    opts = _options(options)
    if recording_id is not None and (not isinstance(recording_id, str)
                                     or not 0 < len(recording_id) <= 256):
        raise ValidationError(f"recording_id must be a string of 1 to 256 characters or None, "
                              f"got {seen(recording_id)}")
    sources = _sources(inputs)
    check_camera_frames(sources, opts)
    rr = import_rerun()
    with atomic_path(out) as tmp:
        try:
            report = _write(rr, sources, tmp, opts, recording_id or out.stem)
        finally:
            _sweep()
    return report


def _write(rr: Any, sources: Sequence[Source], path: Path, options: ViewOptions,
           recording_id: str) -> LogReport:
    """Log ``sources`` into a new recording streamed to ``path``; every stream is closed
    on return (the names here are the only ones: :func:`_sweep` then frees them)."""
    _, rec = new_recording(sources, recording_id)
    streams = [rec]
    del rec
    try:
        blueprint_stream = _save(rr, streams[0], path, _blueprint(rr, sources))
        if blueprint_stream is not None:
            streams.append(blueprint_stream)
            del blueprint_stream
        return log_sources(rr, streams[0], sources, options)
    finally:
        _close(streams)


def _options(options: object) -> ViewOptions:
    if options is None:
        return ViewOptions()
    return check_instance("options", options, ViewOptions, "pass ViewOptions(...) or None")


def _port(name: str, value: object) -> int | None:
    if value is None:
        return None
    return as_int(name, value, low=0, high=65535, fix="0 picks a free port")


def _input_paths(inputs: object) -> list[str | os.PathLike[str]]:
    """The file paths among ``inputs`` (a list of paths and Sources)."""
    if isinstance(inputs, str | bytes | os.PathLike) or not isinstance(inputs, Sequence):
        raise ValidationError(f"inputs must be a list of files or Sources, got {seen(inputs)}; "
                              "pass [path, ...]")
    out: list[str | os.PathLike[str]] = []
    for item in inputs:
        if isinstance(item, Source):
            if item.path is not None:
                out.append(item.path)
        elif isinstance(item, str | os.PathLike):
            out.append(item)
        else:
            raise ValidationError(f"inputs must hold file paths or Sources, got "
                                  f"{type(item).__name__} {seen(item)}")
    return out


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
    opts = _options(options)
    web = _port("web_port", web_port)
    grpc = _port("grpc_port", grpc_port)
    for name, flag in (("open_browser", open_browser), ("block", block)):
        if not isinstance(flag, bool):
            raise ValidationError(f"{name} must be True or False, got {seen(flag)}")
    _input_paths(inputs)
    sources = _sources(inputs)
    check_camera_frames(sources, opts)
    web_port, grpc_port, options = web, grpc, opts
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
    _input_paths(inputs)
    if not inputs:
        raise ValidationError("nothing to show; pass demonstration, plan, episode or model files")
    paths = [x for x in inputs if not isinstance(x, Source)]
    loaded = iter(load_sources(paths)) if paths else iter(())
    out = [check_source(x) if isinstance(x, Source) else next(loaded) for x in inputs]
    roots = [s.root for s in out]
    dup = sorted({r for r in roots if roots.count(r) > 1})
    if dup:
        raise ValidationError(f"two inputs share the entity root(s) {dup}; give them other names")
    return out


__all__ = ["APPLICATION_ID", "new_recording", "serve_recording", "write_recording"]
