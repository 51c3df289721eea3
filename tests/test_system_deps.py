"""`.ci/system-deps`, which `make test` and `.ci/run` run first: its decisions, against a fake PATH.

The fake PATH holds bash, an ``id`` that says who we are, an ``apt-get`` that records its
arguments and "installs" a package by putting its command on the PATH, and whichever of the
needed commands the case has. Nothing is installed for real.
"""

from __future__ import annotations

import os
import shutil
import stat
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / ".ci" / "system-deps"
NEEDED = {"make": "make", "cc": "gcc", "chromium": "chromium"}  # command -> Debian package

APT = """#!{bash}
echo "$*" >> "{log}"
[ "$1" = update ] && exit 0
[ -n "${{FAKE_APT_FAILS:-}}" ] && exit 100
for pkg in "$@"; do
  case "$pkg" in
    gcc) cmd=cc ;;
    -*) continue ;;
    install) continue ;;
    *) cmd="$pkg" ;;
  esac
  [ -n "${{FAKE_APT_NOOP:-}}" ] || {{ printf '#!%s\\nexit 0\\n' "{bash}" > "{bin}/$cmd"; "{chmod}" +x "{bin}/$cmd"; }}
done
"""


def _executable(path: Path, text: str) -> None:
    path.write_text(text, encoding="utf-8")
    path.chmod(path.stat().st_mode | stat.S_IXUSR)


def fake_path(tmp: Path, *, have: set[str], uid: int, apt: bool = True) -> Path:
    bash = shutil.which("bash")
    assert bash is not None
    bin_ = tmp / "bin"
    bin_.mkdir()
    os.symlink(bash, bin_ / "bash")
    _executable(bin_ / "id", f"#!{bash}\necho {uid}\n")
    for cmd in have:
        _executable(bin_ / cmd, f"#!{bash}\nexit 0\n")
    if apt:
        _executable(bin_ / "apt-get", APT.format(bash=bash, chmod=shutil.which("chmod"), log=tmp / "apt.log", bin=bin_))
    return bin_


def run(bin_: Path, tmp: Path, **env: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(bin_ / "bash"), str(SCRIPT)], capture_output=True, text=True, timeout=30,
                          env={"PATH": str(bin_), "TMPDIR": str(tmp), **env})


def apt_calls(tmp: Path) -> list[str]:
    log = tmp / "apt.log"
    return log.read_text(encoding="utf-8").splitlines() if log.exists() else []


@pytest.mark.parametrize("uid", [0, 1000])
def test_nothing_is_done_when_everything_is_there(tmp_path: Path, uid: int) -> None:
    bin_ = fake_path(tmp_path, have=set(NEEDED), uid=uid)
    r = run(bin_, tmp_path)
    assert (r.returncode, r.stdout, r.stderr) == (0, "", "")
    assert apt_calls(tmp_path) == []


def test_as_root_it_installs_what_is_missing_and_only_that(tmp_path: Path) -> None:
    bin_ = fake_path(tmp_path, have={"make"}, uid=0)
    r = run(bin_, tmp_path)
    assert r.returncode == 0, r.stderr
    assert apt_calls(tmp_path) == ["update -qq", "install -y -qq gcc libc6-dev chromium"]
    assert (bin_ / "cc").exists() and (bin_ / "chromium").exists()
    assert r.stderr.splitlines() == [
        "system-deps: installing gcc and libc6-dev for the codegen tests, which compile the generated C, "
        "chromium for the report's browser tests with apt-get"]
    again = run(bin_, tmp_path)  # now all there: a second run does nothing
    assert again.returncode == 0 and apt_calls(tmp_path) == ["update -qq", "install -y -qq gcc libc6-dev chromium"]


def test_without_root_it_stops_with_one_line_saying_how(tmp_path: Path) -> None:
    bin_ = fake_path(tmp_path, have={"make", "cc"}, uid=1000)
    r = run(bin_, tmp_path)
    assert r.returncode == 1 and r.stdout == ""
    assert r.stderr.splitlines() == [
        "system-deps: error: make test needs chromium for the report's browser tests; install them as root: "
        "sudo sh -c 'apt-get update && apt-get install -y chromium'"]
    assert apt_calls(tmp_path) == []


def test_root_without_apt_get_is_told_the_packages(tmp_path: Path) -> None:
    bin_ = fake_path(tmp_path, have={"make", "chromium"}, uid=0, apt=False)
    r = run(bin_, tmp_path)
    assert r.returncode == 1
    (line,) = r.stderr.splitlines()
    assert line.startswith("system-deps: error: make test needs gcc and libc6-dev for the codegen tests")
    assert "this system's package manager (on Debian: apt-get update && apt-get install -y gcc libc6-dev)" in line


@pytest.mark.parametrize(("env", "says"), [({"FAKE_APT_FAILS": "1"}, "apt-get could not install chromium"),
                                           ({"FAKE_APT_NOOP": "1"}, "apt-get ran, but chromium is still not on PATH")])
def test_a_failed_install_is_one_line_and_exit_1(tmp_path: Path, env: dict[str, str], says: str) -> None:
    bin_ = fake_path(tmp_path, have={"make", "cc"}, uid=0)
    r = run(bin_, tmp_path, **env)
    assert r.returncode == 1
    (line,) = [x for x in r.stderr.splitlines() if "error" in x]
    assert says in line


def test_the_browser_and_compiler_the_tests_are_pointed_at_count(tmp_path: Path) -> None:
    bin_ = fake_path(tmp_path, have={"make", "cc", "my-browser"}, uid=1000)
    browser = tmp_path / "my-chromium"
    _executable(browser, "#!/bin/false\n")
    assert run(bin_, tmp_path, GIMBALSTAB_CHROMIUM=str(browser)).returncode == 0
    assert run(bin_, tmp_path, GIMBALSTAB_CHROMIUM="my-browser").returncode == 0  # a command, as the tests take it
    assert run(bin_, tmp_path, GIMBALSTAB_CHROMIUM=str(tmp_path / "absent")).returncode == 1
    assert run(bin_, tmp_path, GIMBALSTAB_CHROMIUM=str(tmp_path)).returncode == 1  # a directory is no browser
    (tmp_path / "x").mkdir()
    without_cc = fake_path(tmp_path / "x", have={"make", "chromium", "clang"}, uid=1000)
    assert run(without_cc, tmp_path, CC="clang -std=c99").returncode == 0  # $CC, as the tests compile with it
    assert run(without_cc, tmp_path).returncode == 1


def test_make_test_and_ci_run_go_through_the_script_first() -> None:
    dry = subprocess.run(["make", "-n", "--no-print-directory", "test"], cwd=ROOT, capture_output=True, text=True, timeout=30,
                         env={**os.environ, "MAKEFLAGS": ""})
    lines = dry.stdout.splitlines()
    assert lines and lines[0] == ".ci/system-deps", lines[:3]
    assert any("pytest" in x for x in lines[1:])
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    assert ci.index(".ci/system-deps") < ci.index("make test")
