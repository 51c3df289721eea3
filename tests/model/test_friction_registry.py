"""The friction-law registry: everything that lists laws is derived from it, and a law from
outside the package (tests/model/toy_friction.py, one module plus one ``register`` line) runs
through config loading, the reference simulation and the friction study."""

from __future__ import annotations

import dataclasses
import shutil
import subprocess
import sys
import textwrap
import tomllib
import typing
import warnings
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

import gimbalstab
from gimbalstab.config import load_scenario, scenario_to_dict
from gimbalstab.config.dump import scenario_to_toml
from gimbalstab.config.schema import scenario_file_model
from gimbalstab.controllers import PaperLQG
from gimbalstab.design import design_scenario
from gimbalstab.errors import ConfigError, ConfigWarning, SimulationError
from gimbalstab.model.friction import friction_law, registry
from gimbalstab.params import FrictionParams, Scenario
from gimbalstab.params_library import FRICTION_LAWS
from gimbalstab.report.study import check_laws, law_parameters, law_scenario, parse_laws
from gimbalstab.sim import kernel, sampled_plant, simulate
from tests.model.toy_friction import LinearDamper, LinearDamperParams

#: The one registry line that adds the toy law at run time (a law registered so has no compiled step).
ENTRY = registry.FrictionLawEntry("linear_damper", LinearDamper, LinearDamperParams, None)
TOY = ENTRY.name


@pytest.fixture
def toy() -> Iterator[int]:
    code = registry.register(ENTRY)
    try:
        yield code
    finally:
        registry.unregister(TOY)


def load(path: Path | None = None, **overrides: dict) -> Scenario:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        return load_scenario(path, overrides=overrides or None)


def test_the_built_in_laws_codes_and_kernel_slots_come_from_the_registry() -> None:
    names = registry.law_names()
    assert names[: len(FRICTION_LAWS)] == FRICTION_LAWS
    for code, e in enumerate(registry.BUILT_IN):
        assert e.law.code == code and registry.entry(e.name) is e
    assert kernel.FRICTION_CODES == tuple(range(len(registry.BUILT_IN)))
    assert kernel.FRICTION_SMOOTHED_COULOMB == registry.entry("coulomb").law.code
    assert [e.name for e in registry.laws() if e.bearing_only] == ["karnopp"]


def test_the_config_schema_lists_the_registered_laws_and_their_tables() -> None:
    friction = scenario_file_model().model_fields["friction"].annotation
    assert friction is not None
    fields = friction.model_fields
    assert typing.get_args(fields["law"].annotation) == registry.law_names()
    for e in registry.laws():
        if e.table is not None:
            sub = fields[e.name].annotation
            assert set(sub.model_fields) == {f.name for f in dataclasses.fields(e.table)}


def test_the_registry_refuses_a_taken_name_and_an_unknown_one() -> None:
    with pytest.raises(ValueError, match="'lugre' is registered already"):
        registry.register(dataclasses.replace(registry.entry("lugre")))
    with pytest.raises(ConfigError, match=r"^friction\.law: must be one of coulomb, .*karnopp, found 'stiction'$"):
        registry.entry("stiction")
    with pytest.raises(ValueError, match="needs a parameter table"):
        registry.register(dataclasses.replace(ENTRY, table=None))
    with pytest.raises(ValueError, match="only the last law registered at run time"):
        registry.unregister("coulomb")
    assert TOY not in registry.law_names()


def test_a_law_from_a_test_module_loads_from_toml(toy: int, tmp_path: Path) -> None:
    assert toy == len(registry.BUILT_IN) and LinearDamper.code == toy and registry.law_names()[-1] == TOY
    path = tmp_path / "damper.toml"
    path.write_text(f'[friction]\nlaw = "{TOY}"\n[friction.{TOY}]\ncoefficient = 3.5\n', encoding="utf-8")
    s = load(path)
    assert s.friction.table(TOY) == LinearDamperParams(coefficient=3.5)
    assert friction_law(s.friction) == LinearDamper(coefficient=3.5)
    # the table may be left out: its dataclass defaults apply
    default = LinearDamper(coefficient=LinearDamperParams().coefficient)
    assert friction_law(load(friction={"law": TOY}).friction) == default
    # written back and read again, the same scenario
    again = tmp_path / "again.toml"
    again.write_text(scenario_to_toml(s), encoding="utf-8")
    assert tomllib.loads(again.read_text())["friction"][TOY] == {"coefficient": 3.5}
    assert load(again) == s


@pytest.mark.parametrize(
    ("table", "match"),
    [
        ({"coefficient": -1.0}, rf"^friction\.{TOY}\.coefficient: must be >= 0, found -1\.0$"),
        ({"coeff": 1.0}, rf"^friction\.{TOY}\.coeff: unknown key$"),
        ({"coefficient": "big"}, rf"^friction\.{TOY}\.coefficient: Input should be a valid number"),
    ],
)
def test_a_registered_laws_bad_values_are_named_by_key_path(toy: int, table: dict, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        load(friction={"law": TOY, TOY: table})


def test_an_unregistered_law_is_refused_by_the_config_and_the_python_api() -> None:
    with pytest.raises(ConfigError, match=rf"^friction\.law: Input should be .*found '{TOY}'$"):
        load(friction={"law": TOY})
    with pytest.raises(ConfigError, match=rf"^law: must be one of coulomb, .*found '{TOY}'$"):
        FrictionParams(coulomb_torque=1.0, smoothing_rate=1e-3, law=TOY)


def test_the_config_record_holds_every_registered_laws_table_and_nothing_more() -> None:
    plain = scenario_to_dict(load())["friction"]
    assert set(plain) == {"law", "relative_rate", "coulomb_torque", "smoothing_rate", *FRICTION_LAWS[1:]}
    registry.register(ENTRY)
    try:
        record = scenario_to_dict(load())["friction"]
    finally:
        registry.unregister(TOY)
    assert record == {**plain, TOY: dataclasses.asdict(LinearDamperParams())}


def test_a_registered_law_runs_in_the_reference_loop_and_the_compiled_engine_refuses_it(toy: int) -> None:
    s = load(friction={"law": TOY, TOY: {"coefficient": 40.0}}, simulation={"duration": 0.3, "discard": 0.1})
    plant, design = sampled_plant(s), design_scenario(s)
    assert isinstance(plant.friction, LinearDamper)
    ref = simulate(plant, PaperLQG(design), duration=0.3, rng=np.random.default_rng(2), engine="reference",
                   record_substeps=True)
    assert ref.diverged_at is None and np.max(np.abs(ref.substep_relative_rate)) > 1e-3
    # the oracle: the law's definition, T_f = b v, at every substep's recorded relative rate
    np.testing.assert_allclose(ref.substep_friction, 40.0 * ref.substep_relative_rate, rtol=1e-15, atol=0.0)
    auto = simulate(plant, PaperLQG(design), duration=0.3, rng=np.random.default_rng(2), record_substeps=True)
    np.testing.assert_array_equal(auto.los_rate, ref.los_rate)  # the default engine falls back to the reference
    with pytest.raises(SimulationError, match="LinearDamper") as info:
        simulate(plant, PaperLQG(design), duration=0.3, rng=np.random.default_rng(2), engine="compiled")
    assert "\n" not in str(info.value)


def test_the_study_lists_a_registered_law(toy: int) -> None:
    assert parse_laws(None) == FRICTION_LAWS + (TOY,)
    assert check_laws([TOY, "coulomb"]) == (TOY, "coulomb")
    s = law_scenario(load(friction={TOY: {"coefficient": 7.0}}), TOY)
    assert (s.friction.law, s.friction.relative_rate) == (TOY, "los")
    assert law_parameters(s) == {"coulomb_torque": s.friction.coulomb_torque, "coefficient": 7.0}


BUILT_IN_RUN = """
import warnings; warnings.simplefilter("ignore")
import numpy as np
from gimbalstab.config import load_scenario
from gimbalstab.controllers import PaperLQG
from gimbalstab.design import design_scenario
from gimbalstab.sim import kernel, sampled_plant, simulate
s = load_scenario(overrides={"friction": {"law": "linear_damper", "linear_damper": {"coefficient": 40.0}},
                             "simulation": {"duration": 0.5, "discard": 0.1}})
plant, design = sampled_plant(s), design_scenario(s)
assert kernel.FRICTION_CODES == (0, 1, 2, 3, 4, 5, 6) and plant.friction.code == 6, kernel.FRICTION_CODES
runs = [simulate(plant, PaperLQG(design), duration=0.5, rng=np.random.default_rng(2), engine=engine,
                 record_substeps=True) for engine in ("compiled", "reference")]
fast, ref = runs
scale = np.max(np.abs(ref.los_rate))
print(np.max(np.abs(fast.los_rate - ref.los_rate)) / scale,
      np.max(np.abs(fast.substep_friction - 40.0 * fast.substep_relative_rate)),
      np.max(np.abs(fast.substep_relative_rate)))
"""


def test_a_law_added_to_the_built_in_entries_runs_in_the_compiled_kernel(tmp_path: Path) -> None:
    # A copy of the package with the toy law as one more module and one more registry line
    # (its entry, with the import of its names): the kernel compiles and runs it.
    src = tmp_path / "src"
    shutil.copytree(Path(gimbalstab.__file__).parent, src / "gimbalstab", ignore=shutil.ignore_patterns("__pycache__"))
    friction = src / "gimbalstab" / "model" / "friction"
    shutil.copy(Path(__file__).with_name("toy_friction.py"), friction / "linear_damper.py")
    registry_py = friction / "registry.py"
    text = registry_py.read_text(encoding="utf-8")
    last = '    FrictionLawEntry("karnopp", Karnopp, KarnoppParams, karnopp_step),\n'
    assert last in text
    text = text.replace(last, last + '    FrictionLawEntry("linear_damper", LinearDamper, LinearDamperParams, linear_damper_step),\n')
    text = text.replace("from gimbalstab.errors import ConfigError\n", "from gimbalstab.errors import ConfigError\n"
                        "from gimbalstab.model.friction.linear_damper import LinearDamper, LinearDamperParams, "
                        "linear_damper_step\n")
    registry_py.write_text(text, encoding="utf-8")
    out = subprocess.run([sys.executable, "-c", textwrap.dedent(BUILT_IN_RUN)], cwd=tmp_path, capture_output=True,
                         text=True, env={"PYTHONPATH": str(src), "PATH": "/usr/bin:/bin"}, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    los_error, torque_error, rel_peak = (float(v) for v in out.stdout.split())
    assert los_error <= 1e-12  # the kernel equals the reference loop, relative to the LOS-rate peak
    assert torque_error <= 1e-15 * 40.0 * rel_peak and rel_peak > 1e-3  # and its torque is b v at each substep
