"""The 3-D viewer: tooluse files as Rerun recordings (optional extra ``viz``).

``tooluse view FILE... [-o out.rrd | --serve]`` logs demonstrations, plans, episodes and
models under one entity root each (``/<kind>/<name>``), on the timelines ``time``
(seconds) and ``sample``; see ``docs/rerun.md`` for the entity tree. The Rerun SDK is
imported only inside these modules' functions: ``import tooluse.viz`` works without it,
and using it without the SDK raises :class:`~tooluse.errors.MissingDependencyError`.

* :mod:`~tooluse.viz.sources` - recognise and load files (:class:`Source`);
* :mod:`~tooluse.viz.log` - what is logged for each kind;
* :mod:`~tooluse.viz.geometry` - the simulator's meshes and forward kinematics;
* :mod:`~tooluse.viz.recording` - :func:`write_recording` (``.rrd``), :func:`serve_recording`.
"""

from __future__ import annotations

from typing import Any

from tooluse.viz._deps import import_rerun, rerun_available
from tooluse.viz.sources import KINDS, Source, detect_kind, load_sources

__all__ = [
    "KINDS",
    "Source",
    "ViewOptions",
    "detect_kind",
    "import_rerun",
    "load_sources",
    "rerun_available",
    "serve_recording",
    "write_recording",
]


def __getattr__(name: str) -> Any:
    # the logging modules import the simulator (MuJoCo): load them on first use
    if name in ("write_recording", "serve_recording"):
        from tooluse.viz import recording

        return getattr(recording, name)
    if name == "ViewOptions":
        from tooluse.viz.log import ViewOptions

        return ViewOptions
    raise AttributeError(f"module 'tooluse.viz' has no attribute {name!r}")
