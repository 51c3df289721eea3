"""The ``[[faults]]`` tables: read from a config file, every bad one refused with its key path."""

from __future__ import annotations

from pathlib import Path

import pytest

from gimbalstab.config import load_faults, load_scenario
from gimbalstab.errors import ConfigError
from gimbalstab.model.faults import Fault

pytestmark = pytest.mark.filterwarnings("ignore::gimbalstab.errors.ConfigWarning")  # the mode near Nyquist


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "faults.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_faults_from_a_file_in_order(tmp_path: Path) -> None:
    path = write(tmp_path, """
[[faults]]
kind = "dropout"
start = 1
end = 1.05
hold = true

[[faults]]
kind = "spike"
start = 2.0
end = 2.5
value = 3.0
every = 4
""")
    assert load_faults(path) == (
        Fault(kind="dropout", start=1.0, end=1.05, hold=True),
        Fault(kind="spike", start=2.0, end=2.5, value=3.0, every=4),
    )
    assert load_faults() == ()  # the preset injects none
    load_scenario(path)  # the scenario reads the same file


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('[[faults]]\nkind = "frozen"\nstart = 1.0\nend = 2.0\n', r"^faults\[0\]\.kind: unknown fault kind 'frozen'"),
        ('[[faults]]\nkind = "nan"\nstart = 1.0\nend = 2.0\n[[faults]]\nkind = "nan"\nstart = 1.0\nend = 0.5\n',
         r"^faults\[1\]\.end: must be > start = 1 s, found 0.5"),
        ('[[faults]]\nkind = "nan"\nstart = -0.5\nend = 2.0\n', r"^faults\[0\]\.start: must be >= 0 s"),
        ('[[faults]]\nkind = "nan"\nstart = 1.0\nend = 2.0\ncolour = 1\n', r"^faults\[0\]\.colour: unknown key"),
        ('[[faults]]\nkind = "nan"\nstart = "1"\nend = 2.0\n', r"^faults\[0\]\.start: "),
        ('[[faults]]\nkind = "nan"\nend = 2.0\n', r"^faults\[0\]\.start: required key is missing"),
        ('[[faults]]\nkind = "nan"\nstart = 1.0005\nend = 1.001\n', r"^faults\[0\]\.end: the window .* holds no sample"),
        ('[faults]\nkind = "nan"\n', r"^faults: must be a value, found a table"),
    ],
)
def test_bad_faults_are_refused_by_the_scenario_loader_too(tmp_path: Path, text: str, message: str) -> None:
    path = write(tmp_path, text)
    for load in (load_scenario, load_faults):
        with pytest.raises(ConfigError, match=message):
            load(path)
