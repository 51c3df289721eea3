"""Design files: the fixed-gain form survives the TOML round trip, and a file made for another plant is refused."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from gimbalstab.analysis.margins import fixed_gain_loop, loop_margins
from gimbalstab.config.design_file import (
    load_design,
    lqg_design_file,
    pi_notch_design_file,
    plant_hash,
    save_design,
    scalar_margins,
)
from gimbalstab.config.designs import default_pi_design_path, load_pi_design
from gimbalstab.controllers import lqg_innovation_monitor
from gimbalstab.design import design_scenario, pi_notch_fixed_gain
from gimbalstab.errors import ConfigError
from tests._helpers import load

FORM_FIELDS = ("A_c", "B_c", "C_c", "D_c", "E_c", "F_c", "F_d")


def _lqg_file(s, tmp_path: Path) -> tuple[object, Path]:
    d = design_scenario(s, delay_aware=True, input_noise_psd=0.5)
    margins = loop_margins(fixed_gain_loop(s, d.controller(), delay=s.sampling.delay))
    f = lqg_design_file(d, s, made={"delay_aware": True, "input_noise_psd": 0.5}, margins=scalar_margins(margins.to_dict()))
    return f, save_design(tmp_path / "design.toml", f)


def test_lqg_form_reads_back_as_written(tmp_path: Path) -> None:
    s = load({"sampling": {"delay": 0.0025}})
    written, path = _lqg_file(s, tmp_path)
    back = load_design(path)
    d = design_scenario(s, delay_aware=True, input_noise_psd=0.5)
    expected = d.controller(friction_estimate=True)  # the form the simulator runs for PaperLQG(d)
    assert back.family == "lqg" and back.form.order == 7
    for name in FORM_FIELDS:
        np.testing.assert_allclose(getattr(back.form, name), getattr(expected, name), rtol=1e-15, atol=0)
    assert (back.form.saturation, back.form.period) == (s.actuator.saturation, s.sampling.period)
    monitor = lqg_innovation_monitor(d, s.monitor)
    assert back.monitor is not None
    np.testing.assert_allclose(back.monitor.H_c, monitor.H_c, rtol=1e-15, atol=0)
    assert (back.monitor.variance, back.monitor.threshold, back.monitor.window) == (
        monitor.variance, monitor.threshold, monitor.window)
    assert back.made == {"delay_aware": True, "input_noise_psd": 0.5}
    assert back.margins["gain_margin_upper_db"] == written.margins["gain_margin_upper_db"]
    assert back.plant_hash == plant_hash(s)
    back.check(s)  # its own config: accepted


def test_pi_notch_file_carries_its_parameters(tmp_path: Path) -> None:
    s = load()
    spec = load_pi_design()
    path = save_design(tmp_path / "pi.toml", pi_notch_design_file(spec, s, made={"source": "test"}, margins={}))
    back = load_design(path)
    assert back.family == "pi-notch" and back.pi_spec == spec and back.monitor is None
    expected = pi_notch_fixed_gain(spec)
    for name in FORM_FIELDS[:5]:
        np.testing.assert_allclose(getattr(back.form, name), getattr(expected, name), rtol=1e-15, atol=0)
    assert load_pi_design(path) == spec  # the PI + notch reader reads the design file too


def test_a_pi_notch_file_of_old_reads_without_hashes() -> None:
    d = load_design(default_pi_design_path())
    assert d.family == "pi-notch" and d.plant_hash == "" and d.pi_spec == load_pi_design()
    d.check(load())  # only the period is checked
    with pytest.raises(ConfigError, match=r"^--design: the design's period 0.0025 s differs from sampling.period = 0.001 s"):
        d.check(load({"sampling": {"period": 0.001}}))


def test_a_design_for_another_plant_is_refused(tmp_path: Path) -> None:
    s = load({"sampling": {"delay": 0.0025}})
    _, path = _lqg_file(s, tmp_path)
    d = load_design(path)
    with pytest.raises(ConfigError, match=r"^--design: the design was made for another plant"):
        d.check(load({"sampling": {"delay": 0.0025}, "gimbal": {"inertia": 4.2}}))
    with pytest.raises(ConfigError, match=r"^--design: the design was made for another plant"):
        d.check(load())  # the delay differs
    with pytest.raises(ConfigError, match=r"^design: the design's period"):
        d.check(load({"sampling": {"delay": 0.0, "period": 0.001}}), option="design")
    # Disturbances and run settings are not the plant: the same controller is tested under any.
    d.check(load({"sampling": {"delay": 0.0025}, "friction": {"coulomb_torque": 3.0}, "simulation": {"duration": 2.0}}))


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda doc: doc["controller"].pop("A_c"), r"^--design: controller\.A_c: required key is missing"),
        (lambda doc: doc["controller"].update(B_c=[[1.0]]), r"^--design: controller\.B_c: must have shape \(7, 2\)"),
        (lambda doc: doc["controller"].update(period="fast"), r"^--design: controller\.period: must be a number"),
        (lambda doc: doc["design"].update(family="mpc"), r"^--design: design\.family: must be one of lqg, pi-notch"),
        (lambda doc: doc.update(extra={}), r"^--design: extra: unknown key"),
        (lambda doc: doc["monitor"].update(window=2.5), r"^--design: monitor\.window: must be an integer"),
        (lambda doc: doc["controller"]["C_c"].__setitem__(0, float("nan")), r"^--design: controller\.C_c: must hold finite"),
        (lambda doc: doc["design"].update(famly="lqg"), r"^--design: design\.famly: unknown key"),
        (lambda doc: doc["design"].update(family="pi-notch"), r"^--design: pi_notch: a pi-notch design file needs"),
        (lambda doc: doc["controller"].pop("saturation"), r"^--design: controller\.saturation: required key is missing"),
    ],
)
def test_a_bad_design_file_is_one_error_naming_the_key(tmp_path: Path, edit, match: str) -> None:  # type: ignore[no-untyped-def]
    from gimbalstab.config.dump import dumps_toml

    _, path = _lqg_file(load({"sampling": {"delay": 0.0025}}), tmp_path)
    doc = tomllib.loads(path.read_text())
    edit(doc)
    path.write_text(dumps_toml(doc))
    with pytest.raises(ConfigError, match=match):
        load_design(path)


def test_plant_hash_follows_the_plant_keys_only() -> None:
    base = load()
    same = [load({"friction": {"coulomb_torque": 3.0}}), load({"simulation": {"seed": 9}}),
            load({"sampling": {"substeps": 4}})]
    other = [load({"gimbal": {"inertia": 4.2}}), load({"gyro": {"frequency_hz": 190.0}}),
             load({"actuator": {"saturation": 5.0}}), load({"sampling": {"delay": 0.001}})]
    assert all(plant_hash(s) == plant_hash(base) for s in same)
    assert len({plant_hash(s) for s in [base, *other]}) == 1 + len(other)
