"""``gimbalstab experiment`` and ``identify`` from the command line: the files, the workflow, bad input."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from tests._helpers import error_lines, run_cli as run

#: A short experiment at reduced substeps: 6 s of one-second periods (two of them the transient).
FAST = "[sampling]\nsubsteps = 8\n"


def strict_json(path: Path) -> dict:
    def no_constants(name: str) -> None:
        raise AssertionError(f"{path.name} holds {name}")

    return json.loads(path.read_text(encoding="utf-8"), parse_constant=no_constants)


@pytest.fixture(scope="module")
def logged(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    root = tmp_path_factory.mktemp("ident")
    cfg = root / "fast.toml"
    cfg.write_text(FAST, encoding="utf-8")
    out = root / "run"
    from gimbalstab.cli import main

    try:
        main(["experiment", "--config", str(cfg), "--duration", "6", "--out", str(out)])
    except SystemExit as exc:
        assert not exc.code
    return cfg, out


def test_experiment_writes_the_log_its_sidecar_and_the_excitation(logged: tuple[Path, Path]) -> None:
    _, out = logged
    assert sorted(p.name for p in out.iterdir()) == ["excitation.csv", "excitation.h", "experiment.csv",
                                                     "experiment.json"]
    lines = (out / "experiment.csv").read_text(encoding="utf-8").splitlines()
    assert lines[0] == "t,r,u,z" and len(lines) == 1 + 6 * 400
    side = strict_json(out / "experiment.json")
    assert side["period"] == 0.0025 and side["samples"] == 2400
    assert side["units"] == {"t": "s", "r": "V", "u": "V", "z": "V"}
    assert side["excitation"]["band_hz"] == [5.0, 190.0] and side["excitation"]["periods"] == 6
    assert len(side["config_hash"]) == 64
    assert "#define GIMBALSTAB_EXCITATION_LENGTH 400" in (out / "excitation.h").read_text(encoding="utf-8")
    assert len((out / "excitation.csv").read_text(encoding="utf-8").splitlines()) == 401


def test_identify_writes_a_plant_that_design_loads(logged: tuple[Path, Path], tmp_path: Path, capsys) -> None:
    cfg, out = logged
    plant = tmp_path / "plant.toml"
    code, stdout, err = run(["identify", str(out / "experiment.csv"), "--config", str(cfg), "--modes", "1",
                             "--out", str(plant), "--figure"], capsys)
    assert code == 0, err
    assert (tmp_path / "plant_frf.png").stat().st_size > 0 and (tmp_path / "plant_frf.svg").exists()
    assert "modes[0].frequency_hz" in stdout and "rigid_body_gain" in stdout
    report = strict_json(tmp_path / "plant.json")
    f = report["physical"]["modes"][0]["frequency_hz"]
    assert abs(f["value"] - 166.0) < 2.0 and f["standard_error"] > 0
    code, stdout, err = run(["design", "--config", str(plant)], capsys)
    assert code == 0 and "loop at the plant input" in stdout, err


def _copy(logged: tuple[Path, Path], tmp_path: Path) -> Path:
    _, out = logged
    for name in ("experiment.csv", "experiment.json"):
        shutil.copy(out / name, tmp_path / name)
    return tmp_path / "experiment.csv"


def _edit_csv(path: Path, *, keep_rows: int | None = None, drop_column: str | None = None,
              nan_at: tuple[int, str] | None = None) -> None:
    rows = [line.split(",") for line in path.read_text(encoding="utf-8").splitlines()]
    header = rows[0]
    if keep_rows is not None:
        rows = rows[: 1 + keep_rows]
    if nan_at is not None:
        rows[nan_at[0]][header.index(nan_at[1])] = "nan"
    if drop_column is not None:
        j = header.index(drop_column)
        rows = [r[:j] + r[j + 1 :] for r in rows]
    path.write_text("\n".join(",".join(r) for r in rows) + "\n", encoding="utf-8")


@pytest.mark.parametrize(
    "edit, extra, message",
    [
        ({"keep_rows": 100}, [], "log: the log lasts 0.25 s, shorter than two periods (0.4 s) of the band's lowest"),
        ({"nan_at": (7, "z")}, [], "experiment.csv:z: row 8: must be finite, found 'nan'"),
        ({"drop_column": "u"}, [], "experiment.csv: missing column(s) u; found t, r, z"),
        ({}, ["--band", "195", "199"], "band_hz: the excitation r has no power in the band [195, 199] Hz"),
        ({}, ["--modes", "two"], None),
    ],
)
def test_bad_logs_give_one_line_exit_2_and_write_nothing(logged, tmp_path, capsys, edit, extra, message) -> None:
    cfg, _ = logged
    data = _copy(logged, tmp_path)
    _edit_csv(data, **edit)
    plant = tmp_path / "out" / "plant.toml"
    argv = ["identify", str(data), "--config", str(cfg), "--out", str(plant)]
    argv += extra if "--modes" in extra else ["--modes", "1", *extra]
    code, out, err = run(argv, capsys)
    lines = error_lines(err)
    assert code == 2 and out == "" and len(lines) == 1, err
    expected = message or "--modes: must be an integer in [0, 8] or 'auto', found 'two'"
    assert lines[0] == f"gimbalstab: error: {expected}" or expected in lines[0], lines[0]
    assert not (tmp_path / "out").exists()


def test_a_missing_sidecar_is_named(logged, tmp_path, capsys) -> None:
    cfg, _ = logged
    data = _copy(logged, tmp_path)
    (tmp_path / "experiment.json").unlink()
    code, _, err = run(["identify", str(data), "--config", str(cfg), "--modes", "1", "--out",
                        str(tmp_path / "p.toml")], capsys)
    assert code == 2 and "experiment.json is missing" in error_lines(err)[0]


def test_an_frf_with_a_non_increasing_frequency_column_is_an_error(tmp_path, capsys) -> None:
    frf = tmp_path / "frf.csv"
    frf.write_text("frequency_hz,re,im,coherence\n10,1,0,0.9\n20,0.5,0.1,0.9\n20,0.4,0.1,0.9\n30,0.3,0.1,0.9\n",
                   encoding="utf-8")
    code, out, err = run(["identify", str(frf), "--modes", "0", "--out", str(tmp_path / "p.toml")], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1
    assert lines[0] == "gimbalstab: error: frf.csv:frequency_hz: must increase strictly; row 4 has 20.0 after 20.0"
    assert not (tmp_path / "p.toml").exists()


def test_an_frf_csv_is_fitted(tmp_path, capsys) -> None:
    """A measured FRF (magnitude and phase) goes through the same fit as a log."""
    import numpy as np

    from gimbalstab.ident import PlantStructure
    from tests._helpers import load
    from tests.ident._data import true_theta

    s = load()
    st = PlantStructure(scenario=s, modes=1, friction_damping=False)
    f = np.arange(5.0, 190.0, 1.0)
    G = st.response(np.array(list(true_theta(s).values())), f)
    rows = "".join(f"{float(fi)!r},{float(20 * np.log10(abs(g)))!r},{float(np.degrees(np.angle(g)))!r}\n" for fi, g in zip(f, G))
    frf = tmp_path / "frf.csv"
    frf.write_text("frequency_hz,magnitude_db,phase_deg\n" + rows, encoding="utf-8")
    code, out, err = run(["identify", str(frf), "--modes", "1", "--out", str(tmp_path / "p.toml")], capsys)
    assert code == 0, err
    report = strict_json(tmp_path / "p.json")
    assert report["physical"]["modes"][0]["frequency_hz"]["value"] == pytest.approx(166.0, rel=1e-6)
    assert report["physical"]["inertia"]["value"] == pytest.approx(7.34, rel=1e-6)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--band", "1", "300"], "--band: needs 0 < low < high < Nyquist = 200 Hz, found [1.0, 300.0]"),
        (["--duration", "1"], "--duration: must be an integer >= 2"),
        (["--rms", "-1"], "--rms: must be a finite number > 0"),
        (["--rate-bias", "fast"], "--rate-bias: must be a rate in rad/s or 'auto', found 'fast'"),
    ],
)
def test_bad_experiment_options_give_one_line_and_write_nothing(tmp_path, capsys, argv, message) -> None:
    out = tmp_path / "run"
    code, stdout, err = run(["experiment", "--out", str(out), *argv], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1 and message in lines[0], err
    assert not out.exists()


@pytest.fixture(scope="module")
def identified(logged: tuple[Path, Path], tmp_path_factory: pytest.TempPathFactory) -> Path:
    cfg, out = logged
    plant = tmp_path_factory.mktemp("plant") / "plant.toml"
    from gimbalstab.cli import main

    try:
        main(["identify", str(out / "experiment.csv"), "--config", str(cfg), "--modes", "1", "--out", str(plant)])
    except SystemExit as exc:
        assert not exc.code
    return plant


def test_identify_on_a_log_of_its_own_config_gives_the_closed_loop_bias(identified: Path) -> None:
    bias = strict_json(identified.with_suffix(".json"))["closed_loop_bias"]
    band = bias["band"]
    assert band["lines"] == 186 and band["frequency_hz"] == [5.0, 190.0]
    for estimate in ("indirect", "direct"):
        assert 0.0 < band[estimate]["rms_relative_error"] < 1.0


def test_validate_writes_its_fits_and_figure(logged, identified, tmp_path, capsys) -> None:
    _, out = logged
    report = tmp_path / "v.json"
    code, stdout, err = run(["validate", str(identified), str(out / "experiment.csv"), "--out", str(report),
                             "--figure"], capsys)
    assert code == 0, err
    # under the rate bias the friction is a constant torque: b is zero to within its noise, and a
    # plant with b is simulated only when it came out positive
    b = strict_json(identified.with_suffix(".json"))["parameters"]["friction_damping"]["value"]
    assert "noise limit" in stdout and ("plant + friction damping b = " in stdout) == (b > 0)
    doc = strict_json(report)
    assert [m["label"].split(" ")[0] for m in doc["models"]] == ["plant"] * (1 + (b > 0))
    assert doc["periods_averaged"] == 4 and doc["lines"] == 186
    for m in doc["models"]:
        assert m["period_fit_percent"] > 0.0 and m["frf_fit_percent"] > 0.0
    assert (tmp_path / "v.png").stat().st_size > 0 and (tmp_path / "v.svg").exists()


@pytest.mark.parametrize(
    "edit, plant_text, sidecar_drop, message",
    [
        ({"drop_column": "u"}, None, None, "experiment.csv: missing column(s) u; found t, r, z"),
        ({"nan_at": (9, "r")}, None, None, "experiment.csv:r: row 10: must be finite, found 'nan'"),
        ({}, "[sampling]\nperiod = 0.001\n", None,
         "p.toml:sampling.period: is 0.001 s, but the log was sampled at 0.0025 s (its sidecar's period)"),
        ({}, None, "controller", "experiment.json:controller: needs the stabilising controller"),
        ({"keep_rows": 100}, None, None, "log: the log lasts 0.25 s, shorter than two periods"),
    ],
)
def test_validate_bad_input_gives_one_line_exit_2_and_writes_nothing(logged, identified, tmp_path, capsys, edit,
                                                                      plant_text, sidecar_drop, message) -> None:
    data = _copy(logged, tmp_path)
    _edit_csv(data, **edit)
    if sidecar_drop:
        side = tmp_path / "experiment.json"
        side.write_text(json.dumps({k: v for k, v in strict_json(side).items() if k != sidecar_drop}), encoding="utf-8")
    plant = tmp_path / "p.toml"
    plant.write_text(plant_text if plant_text is not None else identified.read_text(encoding="utf-8"), encoding="utf-8")
    report = tmp_path / "out" / "v.json"
    code, out, err = run(["validate", str(plant), str(data), "--out", str(report), "--figure"], capsys)
    lines = error_lines(err)
    assert code == 2 and out == "" and len(lines) == 1, err
    assert lines[0].startswith(f"gimbalstab: error: {message}"), lines[0]
    assert not (tmp_path / "out").exists()


def test_validate_refuses_an_frf_and_a_missing_plant(identified, tmp_path, capsys) -> None:
    frf = tmp_path / "frf.csv"
    frf.write_text("frequency_hz,re,im\n10,1,0\n20,0.5,0.1\n", encoding="utf-8")
    code, _, err = run(["validate", str(identified), str(frf)], capsys)
    assert code == 2 and error_lines(err) == ["gimbalstab: error: frf.csv: is an FRF; validate needs an experiment "
                                              "log (t, r, u, z with its .json sidecar)"]
    code, _, err = run(["validate", str(tmp_path / "none.toml"), str(frf)], capsys)
    assert code == 2 and "file not found" in error_lines(err)[0]


@pytest.mark.parametrize("figure", [True, False])
def test_a_log_without_coherence_is_an_error_with_its_figure(logged, tmp_path, capsys, figure: bool) -> None:
    cfg, _ = logged
    quiet = tmp_path / "quiet"
    code, _, err = run(["experiment", "--config", str(cfg), "--duration", "6", "--rms", "0.001", "--out", str(quiet)],
                       capsys)
    assert code == 0, err
    plant = tmp_path / "out" / "plant.toml"
    code, out, err = run(["identify", str(quiet / "experiment.csv"), "--config", str(cfg), "--modes", "1", "--out",
                          str(plant), *(["--figure"] if figure else [])], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1 and "coherence: the coherence of z with the excitation is below 0.5" in lines[0]
    if figure:
        assert lines[0].endswith(f"see {tmp_path / 'out' / 'plant_coherence.png'}")
        assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["plant_coherence.png", "plant_coherence.svg"]
    else:
        assert lines[0].endswith("(--figure draws the coherence)") and not (tmp_path / "out").exists()


def _readme_walk_through() -> tuple[str, list[str]]:
    """The config and the commands of the README's walk-through on a new gimbal."""
    text = (Path(__file__).parents[2] / "README.md").read_text(encoding="utf-8")
    section = text.split("### A walk-through on a new gimbal", 1)[1].split("\n### ", 1)[0]
    config = section.split("    # new_gimbal.toml\n", 1)[1]
    config_lines = []
    for line in config.splitlines():
        if line and not line.startswith("    "):
            break
        config_lines.append(line[4:])
    commands = [line.strip() for line in section.splitlines() if line.startswith("    gimbalstab ")]
    return "\n".join(config_lines) + "\n", commands


def test_the_readme_walk_through_runs(tmp_path, capsys, monkeypatch) -> None:
    """The README's commands, in order, on a shorter experiment (6 s, 8 substeps) of the same gimbal."""
    import shlex

    config, commands = _readme_walk_through()
    assert [c.split()[1] for c in commands] == ["experiment", "identify", "validate", "design", "codegen"]
    monkeypatch.chdir(tmp_path)
    (tmp_path / "new_gimbal.toml").write_text(config + "\n[sampling]\nsubsteps = 8\n", encoding="utf-8")
    for command in commands:
        argv = shlex.split(command)[1:]
        argv += ["--duration", "6"] if argv[0] == "experiment" else []
        code, _, err = run(argv, capsys)
        assert code == 0, (command, err)
    mode = strict_json(tmp_path / "plant.json")["physical"]["modes"][0]
    assert mode["frequency_hz"]["value"] == pytest.approx(140.0, rel=0.01)
    b = strict_json(tmp_path / "plant.json")["parameters"]["friction_damping"]["value"]
    assert len(strict_json(tmp_path / "plant_validation.json")["models"]) == 1 + (b > 0)
    assert (tmp_path / "c_plant" / "gs_lqg.c").is_file()


def test_a_config_whose_period_is_not_the_logs_is_refused_before_the_fit(logged, tmp_path, capsys) -> None:
    from tests._plants import TWO_MODE  # examples/two_mode.toml: T = 1 ms, the log's is 2.5 ms

    _, out = logged
    plant = tmp_path / "plant.toml"
    code, _, err = run(["identify", str(out / "experiment.csv"), "--config", str(TWO_MODE), "--modes", "1",
                        "--out", str(plant)], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1, err
    assert lines[0].startswith("gimbalstab: error: --config: sampling.period = 0.001 s differs from the log's sample "
                               "period 0.0025 s")
    assert not plant.exists()
