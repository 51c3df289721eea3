"""The ``gimbalstab`` command line: thin commands that parse, call one library function and write.

This module imports nothing heavy, so that Ctrl-C while numpy, numba and the commands
are still loading ends as cleanly as Ctrl-C during the work: "interrupted", exit 130.
"""

from __future__ import annotations

import signal
import sys
from typing import Any, NoReturn

EXIT_INTERRUPTED = 130  # 128 + SIGINT, as a shell reports it


def interrupted() -> NoReturn:
    """Print ``gimbalstab: interrupted`` on stderr and exit 130."""
    sys.stderr.write("\ngimbalstab: interrupted\n")
    raise SystemExit(EXIT_INTERRUPTED)


def main(argv: list[str] | None = None) -> None:
    """Entry point of the ``gimbalstab`` script.

    Exits 0 on success, 2 with one line on stderr for any error a user can cause, and
    130 after "interrupted" on Ctrl-C, also while the commands are being imported.
    """
    previous = _watch_sigint()
    try:
        from gimbalstab.cli.app import run

        run(argv)
    except KeyboardInterrupt:
        interrupted()
    except Exception as exc:
        if _caused_by_interrupt(exc):  # e.g. Python wraps it in a RuntimeError inside __set_name__
            interrupted()
        raise
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)
        seen, _SIGINT.seen = _SIGINT.seen, False  # the next command in this process starts afresh
    if seen:  # a Ctrl-C whose KeyboardInterrupt Python swallowed (in a weakref callback, say)
        interrupted()


class _SIGINT:
    seen = False


def interrupt_seen() -> bool:
    """Whether a Ctrl-C came during this command, even one whose KeyboardInterrupt Python swallowed."""
    return _SIGINT.seen


def _on_sigint(signum: int, frame: Any) -> None:
    _SIGINT.seen = True
    raise KeyboardInterrupt


def _watch_sigint() -> Any:
    """Note every SIGINT as well as raising KeyboardInterrupt; returns the handler to restore.

    Python drops a KeyboardInterrupt raised inside a weakref callback or a destructor (it
    prints "Exception ignored"), and an import runs such callbacks: a Ctrl-C there used to let
    the command run on and exit 0. With the note, it still ends as "interrupted", exit 130.
    """
    _SIGINT.seen = False
    try:
        return signal.signal(signal.SIGINT, _on_sigint)
    except ValueError:  # not the main thread: leave the handler alone
        return None


def _caused_by_interrupt(exc: BaseException) -> bool:
    seen: set[int] = set()
    cause: BaseException | None = exc
    while cause is not None and id(cause) not in seen:
        if isinstance(cause, KeyboardInterrupt):
            return True
        seen.add(id(cause))
        cause = cause.__cause__ or cause.__context__
    return False


def __getattr__(name: str) -> Any:
    if name == "app":  # the typer application, loaded on first use
        from gimbalstab.cli.app import app

        return app
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["EXIT_INTERRUPTED", "app", "interrupted", "main"]
