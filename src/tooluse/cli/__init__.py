"""The ``tooluse`` command line: thin typer commands over the library.

Each area registers its commands from its own module (``learn``, ``sim``, ``io``,
``experiment``); user errors (:class:`~tooluse.errors.ToolUseError`, and an
:class:`OSError` on a path) end in a one-line message and exit code 2, never a traceback;
anything else is a bug: exit code 1 with the traceback.
"""

from __future__ import annotations

import importlib
import sys
import traceback
from typing import NoReturn

import typer

from tooluse.errors import ToolUseError

app = typer.Typer(
    name="tooluse",
    help="Teach a dual-arm robot to use human tools from one kinesthetic demonstration.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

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


def one_line(text: str) -> str:
    """``text`` with every run of whitespace (newlines included) folded into one space."""
    return " ".join(str(text).split())


def _fail(message: str) -> NoReturn:
    sys.stderr.write(f"error: {one_line(message)}\n")
    sys.stderr.flush()
    sys.exit(2)


def _click_exceptions() -> tuple[tuple[type[BaseException], ...],
                                 tuple[type[BaseException], ...],
                                 tuple[type[BaseException], ...]]:
    """Click's ClickException, NoArgsIsHelpError and Abort: those of the click typer runs on
    (typer >= 0.20 vendors one as ``typer._click``) and of the installed click."""
    modules = []
    for name in ("typer._click.exceptions", "click.exceptions"):
        try:
            modules.append(importlib.import_module(name))
        except ImportError:
            continue

    def pick(attr: str) -> tuple[type[BaseException], ...]:
        return tuple(getattr(m, attr) for m in modules if hasattr(m, attr))

    return pick("ClickException"), pick("NoArgsIsHelpError"), pick("Abort")


def main(argv: list[str] | None = None) -> None:
    """Entry point of the ``tooluse`` script.

    Exit codes: 0 done; 1 a bug (the traceback is printed) or a failed simulated run
    (``sim run``); 2 a user error: any :class:`~tooluse.errors.ToolUseError` or an
    :class:`OSError` on a path, or a bad option or argument (one line on stderr,
    ``error: ...``).
    """
    click_errors, no_args, abort = _click_exceptions()
    try:
        rv = app(args=argv, prog_name="tooluse", standalone_mode=False)
    except no_args as exc:  # a group without a command: its help
        ctx = getattr(exc, "ctx", None)
        sys.stdout.write(ctx.get_help() + "\n" if ctx is not None else "")
        sys.exit(int(getattr(exc, "exit_code", 2)))
    except click_errors as exc:  # bad options and arguments (UsageError): one line
        ctx = getattr(exc, "ctx", None)
        where = ctx.command_path if ctx is not None else "tooluse"
        message = exc.format_message()  # type: ignore[attr-defined]
        sys.stderr.write(f"error: {one_line(message)} (see: {where} --help)\n")
        sys.exit(int(getattr(exc, "exit_code", 2)))
    except abort:
        sys.stderr.write("Aborted!\n")
        sys.exit(1)
    except ToolUseError as exc:
        _fail(str(exc) or type(exc).__name__)
    except OSError as exc:
        from tooluse._paths import os_error_message

        _fail(os_error_message(exc))
    except Exception:
        traceback.print_exc()
        sys.stderr.write(
            "tooluse: internal error (a bug, not your input); please report it with the "
            "traceback above\n"
        )
        sys.exit(1)
    sys.exit(rv if isinstance(rv, int) and not isinstance(rv, bool) else 0)


if __name__ == "__main__":  # pragma: no cover
    main()
