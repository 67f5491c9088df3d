"""The ``tooluse`` command line: thin typer commands over the library.

Each area registers its commands from its own module (``learn``, ``sim``, ``io``,
``experiment``); user errors (:class:`~tooluse.errors.ToolUseError`) end in a one-line
message and exit code 2, never a traceback.
"""

from __future__ import annotations

import importlib
import sys

import typer
from rich.console import Console

from tooluse.errors import ToolUseError

app = typer.Typer(
    name="tooluse",
    help="Teach a dual-arm robot to use human tools from one kinesthetic demonstration.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
err_console = Console(stderr=True)

#: Modules under tooluse.cli that define ``register(app)``; each adds its commands.
_COMMAND_MODULES = ("learn", "sim", "io", "experiment", "perception", "view", "share")


def _register_all() -> None:
    for name in _COMMAND_MODULES:
        try:
            module = importlib.import_module(f"tooluse.cli.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"tooluse.cli.{name}":
                continue  # that area is not built yet
            raise
        module.register(app)


_register_all()


def main(argv: list[str] | None = None) -> None:
    """Entry point of the ``tooluse`` script."""
    try:
        app(args=argv, standalone_mode=True)
    except ToolUseError as exc:
        err_console.print(f"[bold red]error:[/] {exc}", highlight=False, soft_wrap=True)
        sys.exit(2)


if __name__ == "__main__":  # pragma: no cover
    main()
