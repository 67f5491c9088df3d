"""``tooluse view FILE... [-o out.rrd | --serve]``: tooluse files in Rerun (extra ``viz``)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer

from tooluse.errors import ValidationError


def register(app: typer.Typer) -> None:
    app.command("view")(view)


def view(
    files: Annotated[
        list[Path],
        typer.Argument(metavar="FILE...", help="Demonstrations, plans, episodes (.parquet) "
                       "or models (.json), each under its own entity root."),
    ],
    output: Annotated[
        Path | None, typer.Option("-o", "--output", help="Write the recording (.rrd).")
    ] = None,
    serve: Annotated[
        bool, typer.Option("--serve", help="Serve it to Rerun's web viewer (Ctrl-C ends).")
    ] = False,
    web_port: Annotated[int, typer.Option(help="Web viewer port with --serve (0: any).")] = 9090,
    robot: Annotated[
        bool, typer.Option(help="Show Baxter's meshes posed per sample (episodes, demos "
                           "with joints).")
    ] = True,
    geometry: Annotated[
        bool, typer.Option(help="Show the simulator's tool, table and workpiece geometry.")
    ] = True,
    camera_fps: Annotated[
        float, typer.Option(help="Head-camera frames per second of episodes, 0 to 30 "
                            "(0: none; at most 5000 frames per episode).")
    ] = 2.0,
    browser: Annotated[
        bool, typer.Option(help="With --serve, open the web viewer in a browser.")
    ] = True,
) -> None:
    """Show tooluse files in 3-D and on timelines (Rerun): write an .rrd or serve it.

    Open a written file with the Rerun viewer (``rerun out.rrd``) or at app.rerun.io.
    """
    from rich.console import Console
    from rich.markup import escape

    from tooluse._paths import check_output_path
    from tooluse._validate import as_float, as_int
    from tooluse.viz import ViewOptions, import_rerun, serve_recording, write_recording
    from tooluse.viz.log import MAX_CAMERA_FPS

    if (output is None) == (not serve):
        raise ValidationError("pass exactly one of -o out.rrd (write a file) or --serve")
    as_float("--camera-fps", camera_fps, low=0.0, high=MAX_CAMERA_FPS, unit="frames/s",
             fix="0 shows no head-camera images")
    if serve:
        as_int("--web-port", web_port, low=0, high=65535, fix="0 picks a free port")
    if output is not None:  # before any file is read: .rrd, not one of the inputs
        check_output_path(output, what="-o", inputs=files, suffixes=[".rrd"])
    import_rerun()  # a missing SDK is reported before any work
    options = ViewOptions(robot=robot, geometry=geometry, camera_fps=camera_fps)
    console = Console()
    if output is not None:
        report = write_recording(files, output, options=options)
    else:
        report, uri = serve_recording(files, options=options, web_port=web_port,
                                      open_browser=browser, block=False)
    for note in report.notes:
        console.print(f"[yellow]note:[/] {escape(note)}", highlight=False, soft_wrap=True)
    for root, paths in report.entities.items():
        console.print(f"{root}: {len(paths)} entities", highlight=False, markup=False)
    if output is not None:
        console.print(f"recording written to {output} (open it with: rerun {output})",
                      highlight=False, markup=False, soft_wrap=True)
        return
    console.print(f"serving: web viewer on port {web_port}, data at {uri} (a native viewer: "
                  f"rerun --connect {uri}); press Ctrl-C to stop", highlight=False)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        console.print("stopped", highlight=False)


__all__ = ["register", "view"]
