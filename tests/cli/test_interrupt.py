"""Ctrl-C: "interrupted" on stderr, exit 130, no traceback and no file that looks complete.

The command runs as a real subprocess and gets a real SIGINT. The child's SIGINT is set
back to the default disposition before it starts, because a shell starts background jobs
(such as a test run under ``make test &``) with SIGINT ignored, and the child would inherit it.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")

STARTUP_TIMEOUT = 60.0  # s, for the imports and the numba cache on a loaded machine
# The installed console script, as a user runs it (it sits next to the interpreter in a venv).
SCRIPT = Path(sys.executable).with_name("gimbalstab")


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start(argv: list[str]) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [str(SCRIPT), *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_default_sigint,
    )


def test_the_console_script_is_installed() -> None:
    assert SCRIPT.is_file(), f"no gimbalstab script next to {sys.executable}"


def interrupt(proc: subprocess.Popen[str]) -> tuple[int, str]:
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=STARTUP_TIMEOUT)
    return proc.returncode, err


def test_sigint_during_reproduce_exits_130_and_leaves_no_complete_looking_file(tmp_path: Path) -> None:
    out = tmp_path / "results"
    # 100 s of simulated time takes several seconds: the signal lands in the runs.
    proc = start(["reproduce", "--out", str(out), "--duration", "100"])
    deadline = time.monotonic() + STARTUP_TIMEOUT
    while not out.exists():  # made after the config is read, just before the runs start
        assert proc.poll() is None, proc.communicate()[1]
        assert time.monotonic() < deadline, "reproduce never started"
        time.sleep(0.02)
    time.sleep(0.5)
    assert proc.poll() is None, "reproduce finished before it could be interrupted"
    code, err = interrupt(proc)
    assert code == 130
    assert err.splitlines()[-1] == "gimbalstab: interrupted"
    assert "Traceback" not in err
    assert sorted(p.name for p in out.iterdir()) == []  # no figure, no summary.json, no staging left


def test_sigint_during_import_gives_no_traceback(tmp_path: Path) -> None:
    # The imports (numpy, scipy, numba, matplotlib, the commands) take about a second;
    # 0.3 s after the start is inside them.
    out = tmp_path / "results"
    proc = start(["reproduce", "--out", str(out), "--duration", "100"])
    time.sleep(0.3)
    assert proc.poll() is None
    code, err = interrupt(proc)
    assert code == 130
    assert "gimbalstab: interrupted" in err and "Traceback" not in err
    assert not out.exists() or sorted(p.name for p in out.iterdir()) == []


def test_staged_output_publishes_on_success_and_removes_everything_on_error(tmp_path: Path) -> None:
    from gimbalstab.cli.app import published, staged_output

    out = tmp_path / "out"
    with staged_output(out) as stage:
        (stage / "sub").mkdir()
        (stage / "sub" / "a.txt").write_text("a", encoding="utf-8")
        (stage / "b.json").write_text("{}", encoding="utf-8")
        assert sorted(p.name for p in out.iterdir()) == [stage.name]  # nothing visible yet
        paths = published([stage / "sub" / "a.txt", stage / "b.json"], stage=stage, out=out)
    assert paths == [out / "sub" / "a.txt", out / "b.json"]
    assert sorted(p.name for p in out.iterdir()) == ["b.json", "sub"]
    assert (out / "sub" / "a.txt").read_text(encoding="utf-8") == "a"

    again = tmp_path / "again"
    with pytest.raises(KeyboardInterrupt):
        with staged_output(again) as stage:
            (stage / "half.png").write_bytes(b"\x89PNG")
            raise KeyboardInterrupt
    assert list(again.iterdir()) == []


def test_the_stage_of_a_killed_run_is_removed_by_the_next_run_and_a_running_ones_kept(tmp_path: Path) -> None:
    from gimbalstab.cli.app import STAGE_PREFIX, staged_output

    out = tmp_path / "out"
    killed = subprocess.Popen([sys.executable, "-c", "pass"])
    killed.wait()  # a process id that ran and is gone
    dead = out / f"{STAGE_PREFIX}{killed.pid}-abc123"
    (dead / "sub").mkdir(parents=True)
    (dead / "sub" / "half.png").write_bytes(b"\x89PNG")
    alive = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        busy = out / f"{STAGE_PREFIX}{alive.pid}-def456"  # another command writing into the same directory
        busy.mkdir()
        foreign = out / ".partial-notapid"
        foreign.mkdir()
        with staged_output(out) as stage:
            (stage / "a.txt").write_text("a", encoding="utf-8")
        assert sorted(p.name for p in out.iterdir()) == sorted([busy.name, foreign.name, "a.txt"])
    finally:
        alive.kill()
        alive.wait()


def test_an_interrupt_wrapped_by_python_is_still_an_interrupt(monkeypatch: pytest.MonkeyPatch, capsys) -> None:
    # Ctrl-C while a class body runs __set_name__ reaches us as a RuntimeError caused by it.
    import gimbalstab.cli.app as app_module
    from gimbalstab.cli import main

    def wrapped(argv: list[str] | None = None) -> None:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as exc:
            raise RuntimeError("Error calling __set_name__") from exc

    monkeypatch.setattr(app_module, "run", wrapped)
    with pytest.raises(SystemExit) as info:
        main(["design"])
    assert info.value.code == 130
    assert capsys.readouterr().err.strip() == "gimbalstab: interrupted"


def test_other_errors_are_not_taken_for_an_interrupt(monkeypatch: pytest.MonkeyPatch) -> None:
    import gimbalstab.cli.app as app_module
    from gimbalstab.cli import main

    def broken(argv: list[str] | None = None) -> None:
        raise RuntimeError("a bug")

    monkeypatch.setattr(app_module, "run", broken)
    with pytest.raises(RuntimeError, match="a bug"):
        main(["design"])


def test_a_ctrl_c_whose_keyboard_interrupt_python_swallowed_still_exits_130(monkeypatch, capsys) -> None:
    """Python drops a KeyboardInterrupt raised in a weakref callback; the command then ran on and exited 0."""
    import gimbalstab.cli as cli
    import gimbalstab.cli.app as app

    def run_on(argv):  # type: ignore[no-untyped-def]
        try:
            signal.raise_signal(signal.SIGINT)  # the handler notes it and raises ...
        except KeyboardInterrupt:
            pass  # ... and something between here and main() swallows it
        return None

    monkeypatch.setattr(app, "run", run_on)
    before = signal.getsignal(signal.SIGINT)
    with pytest.raises(SystemExit) as exc:
        cli.main(["design"])
    assert exc.value.code == 130 and "gimbalstab: interrupted" in capsys.readouterr().err
    assert signal.getsignal(signal.SIGINT) is before  # the handler is put back


def test_a_swallowed_ctrl_c_publishes_nothing(tmp_path: Path, monkeypatch) -> None:
    """A Ctrl-C noted but swallowed before the work ended keeps the staged files from being published."""
    import gimbalstab.cli as cli
    from gimbalstab.cli.app import staged_output

    monkeypatch.setattr(cli._SIGINT, "seen", True)
    with pytest.raises(KeyboardInterrupt):
        with staged_output(tmp_path / "out") as stage:
            (stage / "summary.json").write_text("{}", encoding="utf-8")
    assert list((tmp_path / "out").iterdir()) == []
