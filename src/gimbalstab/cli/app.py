"""The typer application, its error handling and its progress display.

Every error the user can cause ends as one line on stderr and exit code 2; a
traceback shown to a user is a bug.
"""

from __future__ import annotations

import sys
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import typer
from typer.exceptions import TyperException

from gimbalstab import __version__
from gimbalstab.errors import GimbalstabError

EXIT_USAGE = 2

app = typer.Typer(
    name="gimbalstab",
    help="Design, simulate and verify friction-compensating gimbal controllers (Li, Hullender & DiRenzo 1998).",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"gimbalstab {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(False, "--version", callback=_version, is_eager=True, help="Print the version."),
) -> None:
    """gimbalstab: friction-compensating control of inertially stabilized gimbals."""


def fail(message: str) -> None:
    """Print ``gimbalstab: error: message`` on stderr and exit 2."""
    sys.stderr.write(f"gimbalstab: error: {' '.join(message.split())}\n")
    raise SystemExit(EXIT_USAGE)


def _show_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: object = None,
    line: str | None = None,
) -> None:
    sys.stderr.write(f"gimbalstab: warning: {message}\n")


class Progress:
    """A one-line progress display on a terminal; silent when stderr is not one."""

    def __init__(self, *, enabled: bool | None = None) -> None:
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self._last = ""

    def __call__(self, stage: str, fraction: float) -> None:
        if not self.enabled:
            return
        width = 30
        filled = int(round(width * fraction))
        text = f"\r{stage:>12} [{'#' * filled}{'.' * (width - filled)}] {fraction:5.0%}"
        if text != self._last:
            sys.stderr.write(text)
            sys.stderr.flush()
            self._last = text

    def close(self) -> None:
        if self.enabled and self._last:
            sys.stderr.write("\r" + " " * len(self._last) + "\r")
            sys.stderr.flush()


@contextmanager
def progress_display() -> Iterator[Callable[[str, float], None]]:
    """A :class:`Progress` that erases itself when the work ends."""
    bar = Progress()
    try:
        yield bar
    finally:
        bar.close()


def main(argv: list[str] | None = None) -> None:
    """Entry point of the ``gimbalstab`` script."""
    from gimbalstab.cli import commands  # noqa: F401  (registers the commands)
    from gimbalstab.cli import compare  # noqa: F401  (registers `tune` and `compare`)
    from gimbalstab.cli import sweep  # noqa: F401  (registers the sweep command)
    from gimbalstab.cli import codegen  # noqa: F401  (registers `codegen`)
    from gimbalstab.cli import tradeoff  # noqa: F401  (registers `tradeoff`)
    from gimbalstab.cli import study  # noqa: F401  (registers the `study` group: `study friction`)
    from gimbalstab.cli import ident  # noqa: F401  (registers `experiment` and `identify`)

    warnings.showwarning = _show_warning
    command = typer.main.get_command(app)
    try:
        command.main(args=argv, prog_name="gimbalstab", standalone_mode=False)
    except (typer.Abort, KeyboardInterrupt):
        sys.stderr.write("gimbalstab: interrupted\n")
        raise SystemExit(130) from None
    except TyperException as exc:  # usage errors: unknown option, bad choice, missing value
        ctx = getattr(exc, "ctx", None)
        if type(exc).__name__ == "NoArgsIsHelpError" and ctx is not None:
            typer.echo(ctx.get_help())
            raise SystemExit(0) from None
        fail(exc.format_message())
    except GimbalstabError as exc:
        fail(str(exc))
    except OSError as exc:
        fail(f"{exc.filename}: {exc.strerror or exc}" if exc.filename else str(exc))
