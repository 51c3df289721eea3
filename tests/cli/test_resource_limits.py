"""Runs too large for the machine are refused before any work, naming the key and the estimate."""

from __future__ import annotations

import pytest

from gimbalstab.errors import ConfigError
from gimbalstab.params import MAX_RUN_BYTES
from gimbalstab.sweep import example_path
from tests._helpers import error_lines, load, run_cli as run


def test_the_run_size_estimate_is_what_a_run_keeps() -> None:
    s = load()  # 20 s at 400 Hz, 64 substeps: 8000 samples of 80 B and 64 base rates of 8 B each
    assert s.run_bytes() == pytest.approx(8000 * (80 + 8 * 64), rel=1e-12)
    longest = MAX_RUN_BYTES / (400 * (80 + 8 * 64))  # s
    load({"simulation": {"duration": 0.99 * longest}})  # just fits
    with pytest.raises(ConfigError, match=r"^sampling\.period, simulation\.duration: a run of .* holds up to about 4\.0\d GiB"):
        load({"simulation": {"duration": 1.01 * longest}})


@pytest.mark.parametrize(
    "argv, message",
    [
        (["simulate", "--duration", "1e9"], "sampling.period, simulation.duration: a run of 1e+09 s at "
         "sampling.period = 0.0025 s with 64 substeps holds up to about 2.21e+05 GiB of signals, more than the "
         "4 GiB a run may use; at most 1.81e+04 s at this period, found 1e+09"),
        (["reproduce", "--duration", "1e9"], "sampling.period, simulation.duration: a run of 1e+09 s"),
    ],
)
def test_a_run_too_long_for_memory_is_refused_up_front(tmp_path, capsys, argv, message) -> None:
    code, out, err = run([*argv, "--out", str(tmp_path / "out")], capsys)
    lines = error_lines(err)
    assert code == 2 and out == "" and len(lines) == 1 and message in lines[0], err
    assert not (tmp_path / "out").exists()


def test_substeps_beyond_the_bound_are_refused(tmp_path, capsys) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_text("[sampling]\nsubsteps = 1000000000\n", encoding="utf-8")
    code, _, err = run(["simulate", "--config", str(cfg)], capsys)
    assert code == 2 and error_lines(err) == [
        "gimbalstab: error: sampling.substeps: must be at most 4096 (each substep is an exact ZOH step, so more "
        "resolve nothing more), found 1000000000"]


@pytest.mark.parametrize(
    "option, value, message",
    [
        ("--samples", "1000000000", "samples: must be at most 10,000,000 runs per controller"),
        ("--duration", "1e9", "duration: a run of 1e+09 s"),
    ],
)
def test_a_sweep_too_large_is_refused_before_it_starts(tmp_path, capsys, option, value, message) -> None:
    code, out, err = run(["sweep", str(example_path()), "--out", str(tmp_path / "out"), "--serial", option, value], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1 and message in lines[0], err
    assert not (tmp_path / "out").exists()


def _metrics(out: str) -> dict[str, str]:
    rows = [line.split() for line in out.splitlines() if line.strip() and not line.startswith(("metric", "-", "|-"))]
    return {r[0].strip("|"): r[-1].strip("|") for r in rows if len(r) >= 2}


def test_a_run_without_out_keeps_no_signals(tmp_path, capsys) -> None:
    """Without --out, `simulate` keeps the metrics only: its memory does not grow with the duration."""
    import tracemalloc

    from tests._helpers import run_cli

    assert run_cli(["simulate", "--duration", "1"], capsys)[0] == 0  # compiled and cached before measuring
    peak, table = {}, {}
    for duration in (30, 120):
        for name, extra in (("metrics", []), ("signals", ["--out", str(tmp_path / f"run{duration}")])):
            tracemalloc.start()
            code, out, err = run_cli(["simulate", "--duration", str(duration)] + extra, capsys)
            peak[name, duration] = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
            assert code == 0, err
            table[name, duration] = _metrics(out)
    more = 90 / 0.0025 * 9 * 8  # 90 s more of a SimResult's nine signals
    assert peak["signals", 120] - peak["signals", 30] > 0.9 * more
    assert peak["metrics", 120] - peak["metrics", 30] < 0.05 * more
    for duration in (30, 120):
        a, b = table["metrics", duration], table["signals", duration]
        assert a.keys() == b.keys() and "los_rate_rms" in a
        for key in a:  # the same metrics, to the table's 6 significant digits
            assert a[key] == b[key], (duration, key)
