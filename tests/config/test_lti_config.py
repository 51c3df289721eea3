"""[gimbal.lti]: the torque-to-rate path as one LTI model in TOML, its modal form, dump and hash."""

from __future__ import annotations

import json
import tomllib
import warnings
from pathlib import Path

import control
import numpy as np
import pytest

from gimbalstab.config import load_scenario
from gimbalstab.config.design_file import plant_hash
from gimbalstab.config.dump import dumps_toml, scenario_to_toml
from gimbalstab.config.selftune import load_selftune_config
from gimbalstab.config.sweep_spec import load_sweep_spec
from gimbalstab.design import design_scenario
from gimbalstab.errors import ConfigError, ConfigWarning
from gimbalstab.model.plant import scenario_model
from gimbalstab.params import GimbalParams, LtiBodyParams
from gimbalstab.sweep import sweepable_keys
from tests._helpers import load
from tests._plants import two_mode

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "lti_plant.toml"
FREQ = np.array([0.5, 5.0, 50.0, 120.0, 166.0, 190.0, 400.0])  # Hz


def brassboard_tf(scenario) -> tuple[list[float], list[float]]:
    """(num, den) of 1/(J s) + sum alpha s / (s^2 + 2 zeta w s + w^2), built by python-control."""
    s = control.tf("s")
    g = 1 / (scenario.gimbal.inertia * s)
    for m in scenario.gimbal.modes:
        g = g + m.modal_gain * s / (s**2 + 2 * m.damping * m.frequency * s + m.frequency**2)
    return [float(c) for c in g.num[0][0]], [float(c) for c in g.den[0][0]]


def brassboard_ss(scenario) -> dict[str, list]:
    """The same path as a state space with outputs los and bearing (the rigid body alone)."""
    s = control.tf("s")
    (mode,) = scenario.gimbal.modes
    w, z, a, J = mode.frequency, mode.damping, mode.modal_gain, scenario.gimbal.inertia
    rigid, flex = control.ss(1 / (J * s)), control.ss(a * s / (s**2 + 2 * z * w * s + w * w))
    A = np.block([[rigid.A, np.zeros((1, 2))], [np.zeros((2, 1)), flex.A]])
    B = np.vstack([rigid.B, flex.B])
    C = np.vstack([np.hstack([rigid.C, flex.C]), np.hstack([rigid.C, np.zeros_like(flex.C)])])
    return {"A": A.tolist(), "B": B.tolist(), "C": C.tolist(), "outputs": ["los", "bearing"],
            "los_output": "los", "bearing_output": "bearing"}


def lti_scenario(scenario):
    """``scenario`` with its gimbal given as [gimbal.lti], the transfer function of its blocks."""
    num, den = brassboard_tf(scenario)
    doc = tomllib.loads(scenario_to_toml(scenario))
    doc["gimbal"] = {"lti": {"num": num, "den": den}}
    return load(doc)


def _invariant(d):
    """The design's coordinate-free part: the LOS-rate, gyro and friction entries of K and G, and the command gain.

    The LTI model's flexible states are other coordinates than the blocks' modes; the LOS rate
    (state 0), the gyro states and the friction are the same states in both.
    """
    keep = [i for i, n in enumerate(d.plant.states.names) if not n.startswith(("mode_", "lti_"))]
    return np.concatenate([np.asarray(d.K)[keep], np.asarray(d.G)[keep], [d.command_gain]])


@pytest.mark.parametrize("make", [load, two_mode])
def test_a_transfer_function_in_toml_gives_the_presets_design(make) -> None:
    ref = make()
    s = lti_scenario(ref)
    d, r = design_scenario(s), design_scenario(ref)
    assert d.plant.states.names[0] == "los_rate" and d.plant.states.names[1] == "lti_1"
    np.testing.assert_allclose(_invariant(d), _invariant(r), rtol=1e-8)
    np.testing.assert_allclose(np.sort_complex(d.estimator_poles), np.sort_complex(r.estimator_poles), rtol=1e-8)
    np.testing.assert_allclose(np.sort_complex(d.regulator_poles), np.sort_complex(r.regulator_poles), rtol=1e-8)
    f = FREQ[FREQ < ref.sampling.nyquist_hz]
    np.testing.assert_allclose(d.controller().linear().frequency_response(f),
                               r.controller().linear().frequency_response(f), rtol=1e-8)


@pytest.mark.parametrize("make", [load, two_mode])
def test_the_modal_form_is_the_presets_inertia_and_modes(make) -> None:
    ref = make()
    g = lti_scenario(ref).gimbal
    assert g.inertia == pytest.approx(ref.gimbal.inertia, rel=1e-10)
    assert len(g.modes) == len(ref.gimbal.modes)
    for m, r in zip(g.modes, ref.gimbal.modes):
        assert m.frequency_hz == pytest.approx(r.frequency_hz, rel=1e-10)
        assert m.damping == pytest.approx(r.damping, rel=1e-8)
        assert m.modal_gain == pytest.approx(r.modal_gain, rel=1e-8)
    assert g.instant_gain == pytest.approx(ref.gimbal.instant_gain, rel=1e-8)


def test_a_state_space_with_a_bearing_output_feeds_bearing_friction() -> None:
    ref = load({"friction": {"relative_rate": "bearing"}})
    s = load({"gimbal": {"lti": brassboard_ss(ref)}, "friction": {"relative_rate": "bearing"}})
    m = scenario_model(s)
    c = m.states.relative_rate("bearing")
    assert float(c @ m.truth.B[:, 0]) == pytest.approx(1.0 / ref.gimbal.inertia, rel=1e-10)
    np.testing.assert_allclose(_invariant(design_scenario(s)), _invariant(design_scenario(ref)), rtol=1e-8)


def test_the_example_loads_and_is_the_brassboard() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        s = load_scenario(EXAMPLE)
    ref = load()
    assert s.gimbal.lti is not None and s.gimbal.lti.num
    assert s.gimbal.inertia == pytest.approx(ref.gimbal.inertia, rel=1e-12)
    assert s.gimbal.modes[0].frequency_hz == pytest.approx(166.0, rel=1e-12)
    assert s.gimbal.modes[0].damping == pytest.approx(0.01, rel=1e-10)
    # the state space in the example's comments is the same path, with the bearing rate
    text = EXAMPLE.read_text(encoding="utf-8")
    block = "\n".join(line[2:] for line in text.splitlines()[text.splitlines().index("# The same path as a state "
                      "space with a bearing-rate output, for friction.relative_rate = \"bearing\":") + 1:])
    ss = GimbalParams.from_lti(LtiBodyParams(**tomllib.loads(block)))
    assert ss.inertia == pytest.approx(ref.gimbal.inertia, rel=1e-10)
    assert ss.modes[0].modal_gain == pytest.approx(-0.16, rel=1e-8)


def test_the_dump_writes_the_model_not_its_modal_form_and_reads_back() -> None:
    s = lti_scenario(load())
    text = scenario_to_toml(s)
    doc = tomllib.loads(text)
    assert "inertia" not in doc["gimbal"] and "modes" not in doc["gimbal"]
    assert doc["gimbal"]["lti"]["num"] == list(s.gimbal.lti.num)
    back = load(doc)
    assert back.gimbal == s.gimbal and plant_hash(back) == plant_hash(s)
    # a preset's dump has no lti table (None is left out, so the preset's plant hash is unchanged)
    assert "lti" not in tomllib.loads(scenario_to_toml(load()))["gimbal"]


def test_the_plant_hash_covers_the_lti_model() -> None:
    ref = load()
    num, den = brassboard_tf(ref)
    a = load({"gimbal": {"lti": {"num": num, "den": den}}})
    b = load({"gimbal": {"lti": {"num": [num[0], num[1], num[2] * (1 + 1e-9)], "den": den}}})
    ss = load({"gimbal": {"lti": brassboard_ss(ref)}})
    assert len({plant_hash(ref), plant_hash(a), plant_hash(b), plant_hash(ss)}) == 4


@pytest.mark.filterwarnings("ignore::gimbalstab.errors.ConfigWarning")
def test_sweeps_cannot_vary_the_modal_form(tmp_path) -> None:
    num, den = brassboard_tf(load())
    (tmp_path / "plant.toml").write_text(dumps_toml({"gimbal": {"lti": {"num": num, "den": den}}}), encoding="utf-8")
    spec = tmp_path / "spec.toml"
    body = 'samples = 2\n[scenario]\nconfig = "plant.toml"\n[parameters."{}"]\ndistribution = "tolerance"\npercent = 5.0\n'
    spec.write_text(body.format("gimbal.modes[0].frequency_hz"), encoding="utf-8")
    with pytest.raises(ConfigError, match=r'^parameters\."gimbal\.modes\[0\]\.frequency_hz": cannot vary .*\[gimbal\.lti\]'):
        load_sweep_spec(spec)
    spec.write_text(body.format("gyro.damping"), encoding="utf-8")
    assert load_sweep_spec(spec).parameters[0].key == "gyro.damping"
    keys = sweepable_keys(load({"gimbal": {"lti": {"num": num, "den": den}}}))
    assert "gyro.damping" in keys and not any(k.startswith(("gimbal.inertia", "gimbal.modes")) for k in keys)


@pytest.mark.filterwarnings("ignore::gimbalstab.errors.ConfigWarning")
def test_selftune_refuses_an_lti_plant(tmp_path) -> None:
    num, den = brassboard_tf(load())
    cfg = tmp_path / "plant.toml"
    cfg.write_text(dumps_toml({"gimbal": {"lti": {"num": num, "den": den}}}), encoding="utf-8")
    with pytest.raises(ConfigError, match=r"^gimbal\.lti: self-tuning schedules designs over a mode's frequency"):
        load_selftune_config(cfg)


def test_the_modal_form_cannot_be_set_apart_from_the_model() -> None:
    g = lti_scenario(load()).gimbal
    with pytest.raises(ConfigError, match=r"^inertia: cannot be set with gimbal\.lti"):
        GimbalParams(inertia=8.0, modes=g.modes, lti=g.lti)


@pytest.mark.parametrize(
    "lti, message",
    [
        ({"num": [1.0], "den": [1.0, 3.0]}, r"^den: needs exactly one pole at s = 0"),
        ({"num": [1.0], "den": [1.0, 0.0, 0.0]}, r"^den: needs exactly one pole at s = 0"),
        ({"num": [1.0], "den": [1.0, -2.0, 0.0]}, r"^den: has a pole in the right half-plane"),
        ({"num": [-1.0], "den": [7.34, 0.0]}, r"^los_output: the rigid-body residue 1/J .* must be > 0"),
        ({"num": [1.0, 0.0], "den": [1.0, 2.0, 1.0, 0.0]}, r"^den: has repeated poles"),
        ({"A": [[0.0]], "B": [[1.0]], "C": [[1.0]], "D": [[0.0], [1.0]]}, r"^D: must be 1 x 1"),
        ({"num": [1.0], "den": [7.34, 0.0], "A": [[0.0]]}, r"^num: give a transfer function .* not both"),
        ({}, r"^give the model as num and den"),
        ({"num": [1.0], "den": [7.34, 0.0], "outputs": ["a", "b"]}, r"^outputs: must name the model's 1 output"),
    ],
)
def test_bad_lti_tables_in_python(lti, message) -> None:
    with pytest.raises(ConfigError, match=message):
        LtiBodyParams(**lti)


def test_the_model_may_come_from_a_json_file_next_to_the_config(tmp_path) -> None:
    ref = load({"friction": {"relative_rate": "bearing"}})
    ss = brassboard_ss(ref)
    (tmp_path / "plant.json").write_text(json.dumps({k: ss[k] for k in ("A", "B", "C", "outputs")}), encoding="utf-8")
    cfg = tmp_path / "gimbal.toml"
    cfg.write_text('[gimbal.lti]\nfile = "plant.json"\nlos_output = "los"\nbearing_output = "bearing"\n'
                   '[friction]\nrelative_rate = "bearing"\n', encoding="utf-8")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        s = load_scenario(cfg)
    assert s.gimbal == load({"gimbal": {"lti": ss}, "friction": {"relative_rate": "bearing"}}).gimbal
    assert "file" not in tomllib.loads(scenario_to_toml(s))["gimbal"]["lti"]  # the dump holds the arrays


@pytest.mark.parametrize(
    "json_text, table, message",
    [
        (None, "", r"^gimbal\.lti\.file: file not found: .*missing\.json$"),
        ("[1, 2]", "", r"^gimbal\.lti\.file: .*plant\.json must hold one JSON object, found list$"),
        ("{", "", r"^gimbal\.lti\.file: .*plant\.json is not valid JSON"),
        ('{"num": [1.0], "den": [7.34, 0.0], "poles": []}', "", r"^gimbal\.lti\.file: .*plant\.json: unknown key 'poles'"),
        ('{"num": [1.0], "den": [7.34, 0.0]}', "num = [2.0]\n", r"^gimbal\.lti\.num: is given in the table and in .*"),
        ('{"num": [1.0, 0.0], "den": [7.34, 0.0]}', "", r"^gimbal\.lti\.file: .*plant\.json: num: has degree 1, den's"),
    ],
)
def test_bad_json_files_are_named(tmp_path, json_text, table, message) -> None:
    name = "missing.json" if json_text is None else "plant.json"
    if json_text is not None:
        (tmp_path / name).write_text(json_text, encoding="utf-8")
    cfg = tmp_path / "gimbal.toml"
    cfg.write_text(f'[gimbal.lti]\nfile = "{name}"\n{table}', encoding="utf-8")
    with pytest.raises(ConfigError, match=message):
        load_scenario(cfg)
