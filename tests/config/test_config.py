"""The TOML boundary: the preset, overrides, and every class of bad input named by key path."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import pytest

from gimbalstab.config import load_scenario, preset_path, scenario_to_dict
from gimbalstab.errors import ConfigError, ConfigWarning
from tests.conftest import quiet_scenario


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "user.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_preset_holds_table_one(brassboard):
    s = brassboard
    assert (s.gimbal.inertia, s.gimbal.modes[0].modal_gain, s.gimbal.modes[0].damping) == (7.34, -0.16, 0.01)
    assert (s.gimbal.modes[0].frequency_hz, s.gyro.frequency_hz, s.gyro.damping) == (166.0, 159.0, 0.5)
    assert (s.actuator.amplifier_gain, s.actuator.torque_constant, s.gyro.scale_factor) == (0.1, 38.0, 8.73)
    assert (s.friction.coulomb_torque, s.estimator.process_noise_psd, s.regulator.control_weight) == (4.47, 250.0, 1e-7)
    assert s.estimator.measurement_noise_psd == 5e-7 and s.gyro_noise.psd == 5e-7  # docs/model.md, reading 3
    assert math.isinf(s.estimator.friction_time_constant)
    assert s.sampling.period == 0.0025 and s.actuator.saturation == 10.0
    assert s.base_motion.lead_time_constant == pytest.approx(1 / (8 * math.pi), rel=1e-15)
    assert (s.simulation.duration, s.simulation.seed, s.simulation.discard) == (20.0, 1, 0.5)


def test_preset_warns_that_the_mode_is_near_nyquist():
    with pytest.warns(ConfigWarning, match=r"gimbal.modes\[0\].frequency_hz = 166 Hz.*within 20 %"):
        load_scenario()


def test_no_warning_when_modes_are_far_from_nyquist():
    with warnings.catch_warnings():
        warnings.simplefilter("error", ConfigWarning)
        load_scenario(overrides={"sampling": {"period": 0.001}})


def test_user_file_overrides_a_subset(tmp_path):
    path = write(tmp_path, "[gimbal]\nmode_frequency_hz = 150.0\n[simulation]\nseed = 7\n")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        s = load_scenario(path)
    assert s.gimbal.modes[0].frequency_hz == 150.0 and s.simulation.seed == 7
    assert s.gimbal.inertia == 7.34  # untouched keys keep the preset's values


def test_integers_are_accepted_for_floats(tmp_path):
    s = quiet_scenario(gimbal={"inertia": 7})
    assert s.gimbal.inertia == 7.0


def test_scenario_round_trips_through_dict(brassboard):
    d = scenario_to_dict(brassboard)
    assert d["estimator"]["friction_time_constant"] == "inf"
    assert d["gimbal"]["inertia"] == 7.34


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("[gimbal]\ninertai = 1.0\n", r"^gimbal\.inertai: unknown key$"),
        ("[gimbl]\ninertia = 1.0\n", r"^gimbl: unknown key$"),
        ("[gimbal]\ninertia = nan\n", r"^gimbal\.inertia: must be a finite number, found NaN$"),
        ("[gimbal]\ninertia = inf\n", r"^gimbal\.inertia: must be a finite number, found inf$"),
        ("[gimbal]\ninertia = -7.34\n", r"^gimbal\.inertia: must be > 0, found -7\.34$"),
        ("[estimator]\nmeasurement_noise_psd = 0.0\n", r"^estimator\.measurement_noise_psd: must be > 0"),
        ("[regulator]\ncontrol_weight = 0.0\n", r"^regulator\.control_weight: must be > 0"),
        ("[gimbal]\nmode_damping = -0.01\n", r"^gimbal\.modes\[0\]\.damping: must be >= 0"),
        ("[sampling]\nsubsteps = 0\n", r"^sampling\.substeps: must be > 0"),
        ("[sampling]\nsubsteps = 6.5\n", r"^sampling\.substeps: "),
        ("[sampling]\nperiod = 'fast'\n", r"^sampling\.period: .*valid number"),
        ("[simulation]\nseed = true\n", r"^simulation\.seed: "),
        ("[simulation]\ndiscard = 30.0\n", r"^simulation\.discard: must be shorter"),
        ("[sampling]\nperiod = 0.004\n", r"^sampling\.period: Nyquist frequency 125 Hz is below the mode gimbal"),
        ("[gimbal]\nmode_frequency_hz = 100.0\n[sampling]\nperiod = 0.0032\n", r"^sampling\.period: Nyquist frequency 156\.2 Hz is below the mode gyro"),
        ("gimbal = 3\n", r"^gimbal: must be a table"),
        ("[gimbal]\ninertia = [1, 2]\n", r"^gimbal\.inertia: .*valid number"),
        ("[gimbal\n", r"is not valid TOML"),
    ],
)
def test_bad_input_names_its_key(tmp_path, text, match):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        with pytest.raises(ConfigError, match=match):
            load_scenario(write(tmp_path, text))


def test_missing_file_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match=r"config file not found: .*nope\.toml"):
        load_scenario(tmp_path / "nope.toml")


def test_unknown_preset():
    with pytest.raises(ConfigError, match="unknown preset 'lab'"):
        preset_path("lab")


def test_finite_friction_time_constant_is_accepted():
    s = quiet_scenario(estimator={"friction_time_constant": 2.0})
    assert s.estimator.friction_time_constant == 2.0


@pytest.mark.parametrize("delay", [-1e-4, 0.003])
def test_delay_outside_the_sample_is_rejected(tmp_path, delay):
    with pytest.raises(ConfigError, match=r"^sampling\.delay: must lie in \[0, T\] = \[0, 0\.0025\] s"):
        quiet_scenario(sampling={"delay": delay})


def test_delay_defaults_to_zero_and_may_be_a_whole_sample(brassboard):
    assert brassboard.sampling.delay == 0.0
    assert quiet_scenario(sampling={"delay": 0.0025}).sampling.delay == 0.0025


@pytest.mark.parametrize(
    ("simulation", "match"),
    [
        ({"step_rate": 0.0}, r"^simulation\.step_rate: must be non-zero.*found 0\.0$"),
        ({"step_duration": 0.001}, r"^simulation\.step_duration: must cover at least 20 samples .*found 0\.001 s$"),
        ({"step_duration": 0.0499}, r"^simulation\.step_duration: must cover at least 20 samples"),
    ],
)
def test_a_step_test_that_cannot_be_measured_is_refused(simulation, match):
    with pytest.raises(ConfigError, match=match):
        quiet_scenario(simulation=simulation)


def test_the_shortest_measurable_step_test_and_a_negative_step_are_accepted():
    s = quiet_scenario(simulation={"step_duration": 0.05, "step_rate": -0.05})
    assert s.simulation.step_duration == 0.05 and s.simulation.step_rate == -0.05


def test_a_utf8_byte_order_mark_is_accepted(tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf[gimbal]\nmode_frequency_hz = 150.0\n")
    s = load_scenario(path)
    assert s.gimbal.modes[0].frequency_hz == 150.0


def test_a_byte_order_mark_in_a_data_file_is_accepted(tmp_path):
    table = tmp_path / "psd.csv"
    table.write_bytes(b"\xef\xbb\xbf0.1,1e-6\n10,1e-6\n100,1e-8\n")  # no header: the mark sits on a number
    path = tmp_path / "c.toml"
    path.write_text('[base_motion]\nmodel = "psd_table"\n[base_motion.psd_table]\nfile = "psd.csv"\n', encoding="utf-8")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        s = load_scenario(path)
    assert s.base_motion.psd_table.frequency_hz == (0.1, 10.0, 100.0)


def test_a_design_file_with_a_byte_order_mark_is_read(tmp_path):
    from gimbalstab.config.designs import default_pi_design_path, load_pi_design, load_tuning_metadata

    path = tmp_path / "pi.toml"
    path.write_bytes(b"\xef\xbb\xbf" + default_pi_design_path().read_bytes())
    assert load_pi_design(path) == load_pi_design()
    assert load_tuning_metadata(path) == load_tuning_metadata()


def test_a_mode_at_the_nyquist_frequency_is_allowed_with_its_own_warning() -> None:
    import warnings

    from gimbalstab.errors import ConfigWarning

    at = {"sampling": {"period": 0.5 / 166.0}}  # the Nyquist frequency is the mode's, 166 Hz
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        s = load_scenario(overrides=at)
    texts = [str(w.message) for w in caught if issubclass(w.category, ConfigWarning)]
    assert s.sampling.nyquist_hz == pytest.approx(166.0)
    assert any("is at the Nyquist frequency" in t and "gimbal.modes[0]" in t for t in texts), texts
    with pytest.raises(ConfigError, match=r"^sampling\.period: Nyquist frequency 165\.8 Hz is below the mode"):
        load_scenario(overrides={"sampling": {"period": 0.5 / 165.8}})


def test_the_near_nyquist_warning_can_be_silenced_but_not_the_one_at_nyquist() -> None:
    import warnings

    from gimbalstab.errors import ConfigWarning

    def messages(overrides: dict) -> list[str]:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            load_scenario(overrides=overrides)
        return [str(w.message) for w in caught if issubclass(w.category, ConfigWarning)]

    assert any("within 20 %" in t for t in messages({}))
    assert not any("Nyquist" in t for t in messages({"sampling": {"near_nyquist_warning": False}}))
    quiet_at = messages({"sampling": {"near_nyquist_warning": False, "period": 0.5 / 166.0}})
    assert any("is at the Nyquist frequency" in t for t in quiet_at) and not any("within 20 %" in t for t in quiet_at)


def test_the_loop_delay_is_bounded_at_its_sample_count_from_both_sides():
    from gimbalstab.params import MAX_DELAY_SAMPLES

    T = 0.0025
    at = load_scenario(overrides={"gyro": {"transport_delay": MAX_DELAY_SAMPLES * T - 0.001},
                                  "sampling": {"delay": 0.001, "near_nyquist_warning": False}})
    assert at.loop_delay == pytest.approx(MAX_DELAY_SAMPLES * T, rel=1e-12)
    with pytest.raises(ConfigError, match=r"^gyro\.transport_delay: gives a loop delay of 0\.2505 s with sampling\.delay, "
                                          r"100\.2 samples"):
        load_scenario(overrides={"gyro": {"transport_delay": MAX_DELAY_SAMPLES * T - 0.0005},
                                 "sampling": {"delay": 0.001, "near_nyquist_warning": False}})


def test_a_plant_whose_sampled_model_overflows_names_the_gimbal_key():
    with pytest.raises(ConfigError, match=r"^gimbal\.inertia: the plant sampled at sampling\.period = 0\.0025 s overflows"):
        load_scenario(overrides={"gimbal": {"inertia": 1e-300}, "sampling": {"near_nyquist_warning": False}})
    big_mode = {"inertia": 7.34, "modes": [{"frequency_hz": 100.0, "damping": 0.01, "modal_gain": -1e305}]}
    with pytest.raises(ConfigError, match=r"^gimbal\.modes: the plant sampled"):
        load_scenario(overrides={"gimbal": big_mode, "sampling": {"near_nyquist_warning": False}})
    load_scenario(overrides={"gimbal": {"inertia": 1e-3}, "sampling": {"near_nyquist_warning": False}})  # small, finite
