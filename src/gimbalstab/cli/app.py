"""The typer application, its error handling and its progress display.

Every error the user can cause ends as one line on stderr and exit code 2; a
traceback shown to a user is a bug.
"""

from __future__ import annotations

import dataclasses
import os
import shlex
import shutil
import sys
import tempfile
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import typer
from typer.exceptions import TyperException

from gimbalstab import __version__
from gimbalstab.cli import EXIT_INTERRUPTED, interrupt_seen, interrupted
from gimbalstab.errors import ConfigError, ConfigWarning, GimbalstabError
from gimbalstab.params import Scenario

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


def command_line(ctx: typer.Context) -> str:
    """The command as parsed, written out as a user would type it again.

    Every option with a value is spelled out (defaults included, ``None`` left out), so the
    line stays valid when a default changes.
    """
    words = ctx.command_path.split()
    for param in ctx.command.params:
        value = ctx.params.get(param.name or "")
        kind = getattr(param, "param_type_name", "")  # typer ships its own click: no isinstance
        if value is None or kind not in ("option", "argument"):
            continue
        if kind == "argument":
            words.append(str(value))
        elif getattr(param, "is_flag", False) and param.secondary_opts:
            words.append(param.opts[0] if value else param.secondary_opts[0])
        elif getattr(param, "is_flag", False):
            if value:
                words.append(param.opts[0])
        elif isinstance(value, (list, tuple)):  # an option given more than once, e.g. --design A --design B
            for item in value:
                words += [param.opts[0], str(item)]
        else:
            words += [param.opts[0], str(value.value if hasattr(value, "value") else value)]
    return shlex.join(words)


def _show_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: object = None,
    line: str | None = None,
) -> None:
    text = str(message)
    if text in _SHOWN:  # once per command: the same scenario is often built more than once
        return
    _SHOWN.add(text)
    sys.stderr.write(f"gimbalstab: warning: {text}\n")


_SHOWN: set[str] = set()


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


def check_out(path: Path, *, option: str = "--out", is_file: bool = False) -> None:
    """Refuse, before any work, an output that cannot be written: one line naming ``option``.

    The directory that would hold it (``path`` itself, or a file's parent) is not created here:
    its nearest existing ancestor must be a directory, and a file is made and removed in it,
    the only test that holds for every user (root included) and every file system (read-only
    mounts). A file output that names an existing directory is refused too.
    """
    if is_file and path.is_dir():
        raise ConfigError(f"{path} is a directory: name the file to write", key=option)
    directory = path.parent if is_file else path
    existing = next(p for p in (directory, *directory.absolute().parents) if p.exists())
    if not existing.is_dir():
        raise ConfigError(f"cannot write into {directory}: {existing} is a file, not a directory", key=option)
    try:
        fd, probe = tempfile.mkstemp(prefix=f"{STAGE_PREFIX}{os.getpid()}-check-", dir=existing)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ConfigError(f"cannot write into {existing}: {exc.strerror or exc}", key=option) from None


@contextmanager
def staged_output(out: Path, *, option: str = "--out") -> Iterator[Path]:
    """A hidden staging directory inside ``out`` whose files move into ``out`` when the work ends.

    Every file is written into the staging directory and moved into place by
    :func:`os.replace` (atomic on one file system) only after the block has completed.
    On any exception, Ctrl-C included, the staging directory and whatever was written
    into it are removed, so an interrupted command leaves no half-written file behind.
    A process killed outright (SIGKILL, a power cut) cannot clean up: its staging directory,
    named by its process id, is removed by the next command into ``out`` once no process of
    that id is running.

    Parameters
    ----------
    out
        The output directory (created if missing, before any work starts).
    option
        The option that named ``out``, named by the one-line error if it cannot be written.

    Yields
    ------
    Path
        The staging directory: write there, and name a file to the user as
        ``out / path.relative_to(staging)`` (see :func:`published`).
    """
    check_out(out, option=option)
    out.mkdir(parents=True, exist_ok=True)
    _remove_stale_stages(out)
    stage = Path(tempfile.mkdtemp(prefix=f"{STAGE_PREFIX}{os.getpid()}-", dir=out))
    try:
        yield stage
        if interrupt_seen():  # a Ctrl-C that Python swallowed (in an import's weakref callback) publishes nothing
            raise KeyboardInterrupt
        for path in sorted(stage.rglob("*")):
            if path.is_file():
                target = out / path.relative_to(stage)
                target.parent.mkdir(parents=True, exist_ok=True)
                os.replace(path, target)
    finally:
        shutil.rmtree(stage, ignore_errors=True)


#: The staging directories' prefix, followed by the writing process's id.
STAGE_PREFIX = ".partial-"


def _remove_stale_stages(out: Path) -> None:
    """Remove the staging directories in ``out`` of processes that no longer run."""
    for stage in out.glob(f"{STAGE_PREFIX}*-*"):
        pid = stage.name[len(STAGE_PREFIX):].split("-", 1)[0]
        if pid.isdigit() and stage.is_dir() and not _running(int(pid)):
            shutil.rmtree(stage, ignore_errors=True)


def _running(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def published(paths: list[Path], *, stage: Path, out: Path) -> list[Path]:
    """Where the files written into ``stage`` end up once :func:`staged_output` has moved them."""
    return [out / path.relative_to(stage) for path in paths]


def out_path(value: str | Path) -> Path:
    """Parse a ``--out`` value (``parser=out_path``): any path but an empty one.

    An empty string would otherwise become ``Path(".")`` and the command would write its
    files into the working directory.
    """
    text = str(value) if isinstance(value, Path) else value
    if not text.strip():
        raise typer.BadParameter(f"must be a path, found {value!r}")
    return Path(text)


def comma_items(text: str, *, option: str) -> tuple[str, ...]:
    """The comma-separated items of an option's value, stripped; an empty item (``6,,7``, ``6,``) is refused.

    An empty or blank value, or commas alone, is no items (the caller says whether that is allowed).
    """
    items = tuple(x.strip() for x in text.split(","))
    if not any(items):
        return ()
    if not all(items):
        raise ConfigError(f"has an empty item in {text!r}: separate the values with single commas", key=option)
    return items


@contextmanager
def option_keys(**options: str) -> Iterator[None]:
    """Name the command-line option, not the field it fills, in a ConfigError raised in the block.

    Parameters
    ----------
    options
        Field name (the error's key) to option, e.g. ``gain_margins_db="--gm"``.
    """
    try:
        yield
    except ConfigError as exc:
        if exc.key in options:
            raise ConfigError(exc.message, key=options[exc.key]) from None
        raise


def check_run_length(scenario: Scenario, value: float | None, *, option: str) -> None:
    """Refuse, before any work, a run length that the ``[simulation]`` table would refuse as its duration,
    or one too long for memory (:meth:`~gimbalstab.params.Scenario.check_run_size`).

    Raises
    ------
    ConfigError
        Naming ``option``, e.g. ``--test-duration: must be shorter ...``.
    """
    if value is None:
        return
    sim = scenario.simulation
    try:
        dataclasses.replace(sim, duration=value)
    except ConfigError as exc:
        # The table names its own field; a run length too short is the discard's complaint.
        message = exc.message if exc.key == "duration" else (
            f"must be longer than simulation.discard = {sim.discard} s, found {value!r}"
        )
        raise ConfigError(message, key=option) from None
    check_run_size(scenario, value, option=option)


def check_run_size(scenario: Scenario, value: float, *, option: str) -> None:
    """Refuse, before any work, a run of ``value`` s too long for memory, naming ``option``."""
    try:
        scenario.check_run_size(value)
    except ConfigError as exc:
        raise ConfigError(exc.message, key=option) from None


def run(argv: list[str] | None = None) -> None:
    """Register the commands and run one; errors end as one line and exit 2 (see :func:`gimbalstab.cli.main`)."""
    from gimbalstab.cli import commands  # noqa: F401  (registers the commands)
    from gimbalstab.cli import compare  # noqa: F401  (registers `tune` and `compare`)
    from gimbalstab.cli import sweep  # noqa: F401  (registers the sweep command)
    from gimbalstab.cli import codegen  # noqa: F401  (registers `codegen`)
    from gimbalstab.cli import tradeoff  # noqa: F401  (registers `tradeoff`)
    from gimbalstab.cli import study  # noqa: F401  (registers the `study` group: `study friction`)
    from gimbalstab.cli import ident  # noqa: F401  (registers `experiment` and `identify`)
    from gimbalstab.cli import faults  # noqa: F401  (registers `faults`)
    from gimbalstab.cli import selftune  # noqa: F401  (registers `selftune`)

    warnings.showwarning = _show_warning
    warnings.simplefilter("always", ConfigWarning)  # each is shown once per command by _show_warning
    _SHOWN.clear()
    command = typer.main.get_command(app)
    try:
        # Outside standalone mode typer turns Ctrl-C into the return value 130 and
        # `typer.Exit(code)` into `code`; neither may be dropped.
        code = command.main(args=argv, prog_name="gimbalstab", standalone_mode=False)
    except (typer.Abort, KeyboardInterrupt):
        interrupted()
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
    except MemoryError:
        fail(
            "not enough memory for this run; shorten it (--duration, simulation.duration) "
            "or use fewer sampling.substeps"
        )
    if code == EXIT_INTERRUPTED:
        interrupted()
    if isinstance(code, int) and code != 0:
        raise SystemExit(code)
