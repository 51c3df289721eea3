"""Reading what ``identify`` accepts: an experiment log (CSV + JSON sidecar) or a measured FRF (CSV).

Every defect is a :class:`~gimbalstab.errors.ConfigError` naming the file and the column:
a missing column, a NaN or empty cell, a time or frequency column that does not increase.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from gimbalstab.errors import ConfigError, check_readable
from gimbalstab.ident.experiment import COLUMNS, ExperimentLog
from gimbalstab.ident.frf import FRFEstimate

Array = np.ndarray


def _read_columns(path: Path) -> dict[str, Array]:
    check_readable(path, what="file")
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except FileNotFoundError:
        raise ConfigError(f"file not found: {path}") from None
    except (IsADirectoryError, PermissionError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read {path}: {exc.__class__.__name__}") from None
    if not rows:
        raise ConfigError(f"{path} is empty")
    header = [h.strip() for h in rows[0]]
    data = rows[1:]
    out: dict[str, Array] = {}
    for j, name in enumerate(header):
        values = np.empty(len(data))
        for i, row in enumerate(data):
            cell = row[j].strip() if j < len(row) else ""
            try:
                values[i] = float(cell)
            except ValueError:
                raise ConfigError(f"row {i + 2}: {cell!r} is not a number", key=f"{path.name}:{name}") from None
            if not math.isfinite(values[i]):
                raise ConfigError(f"row {i + 2}: must be finite, found {cell!r}", key=f"{path.name}:{name}")
        out[name] = values
    return out


def _require(cols: dict[str, Array], names: tuple[str, ...], path: Path) -> None:
    missing = [n for n in names if n not in cols]
    if missing:
        raise ConfigError(f"missing column(s) {', '.join(missing)}; found {', '.join(cols) or 'none'}",
                          key=path.name)


def _increasing(values: Array, *, key: str) -> None:
    bad = np.flatnonzero(np.diff(values) <= 0)
    if len(bad):
        i = int(bad[0])
        raise ConfigError(f"must increase strictly; row {i + 3} has {float(values[i + 1])!r} after {float(values[i])!r}", key=key)


def load_log(path: Path) -> ExperimentLog:
    """An experiment log ``DATA.csv`` (columns t, r, u, z) with its sidecar ``DATA.json``.

    The sidecar gives the sample period and the excitation (band, period); ``t`` must
    advance by that period.
    """
    side = path.with_suffix(".json")
    check_readable(path, what="file")
    if side.exists():  # a missing one is said below, with what it gives
        check_readable(side, what="the log's sidecar")
    try:
        meta: dict[str, Any] = json.loads(side.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"the log's sidecar {side} is missing (it gives the period and the excitation)") from None
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{side} is not valid JSON: {exc}") from None
    period = meta.get("period")
    exc_meta = meta.get("excitation")
    if not isinstance(period, (int, float)) or not period > 0:
        raise ConfigError(f"must be a number > 0 s, found {period!r}", key=f"{side.name}:period")
    if not isinstance(exc_meta, dict) or not all(k in exc_meta for k in ("band_hz", "period_s")):
        raise ConfigError("needs an excitation table with band_hz and period_s", key=f"{side.name}:excitation")
    cols = _read_columns(path)
    _require(cols, tuple(COLUMNS), path)
    t = cols["t"]
    if len(t) < 2:
        raise ConfigError(f"holds {len(t)} samples", key=path.name)
    _increasing(t, key=f"{path.name}:t")
    if not np.allclose(np.diff(t), period, rtol=1e-6, atol=1e-9 * period):
        raise ConfigError(f"must advance by the sidecar's period {period} s", key=f"{path.name}:t")
    rest = {k: v for k, v in meta.items() if k not in ("period", "samples", "units")}
    return ExperimentLog(t=t, r=cols["r"], u=cols["u"], z=cols["z"], period=float(period), meta=rest)


def load_frf(path: Path, *, period: float) -> FRFEstimate:
    """A measured FRF from u (V) to z (V): ``frequency_hz``, then ``re``/``im`` or ``magnitude_db``/``phase_deg``.

    An optional ``coherence`` column (in (0, 1]) sets the weights, sigma = |G| sqrt((1 - gamma^2) / gamma^2);
    without it every line has the same relative weight. The number of averages is unknown, so the
    fit scales the parameters' covariance by its reduced chi-square.
    """
    cols = _read_columns(path)
    _require(cols, ("frequency_hz",), path)
    f = cols["frequency_hz"]
    if len(f) < 2:
        raise ConfigError(f"holds {len(f)} lines", key=f"{path.name}:frequency_hz")
    _increasing(f, key=f"{path.name}:frequency_hz")
    if not f[0] > 0 or not f[-1] < 0.5 / period:
        raise ConfigError(f"must lie in (0, {0.5 / period:g}) Hz (Nyquist of sampling.period)",
                          key=f"{path.name}:frequency_hz")
    if "re" in cols and "im" in cols:
        G = cols["re"] + 1j * cols["im"]
    elif "magnitude_db" in cols and "phase_deg" in cols:
        G = 10.0 ** (cols["magnitude_db"] / 20.0) * np.exp(1j * np.deg2rad(cols["phase_deg"]))
    else:
        raise ConfigError("needs columns re, im or magnitude_db, phase_deg", key=path.name)
    if "coherence" in cols:
        gamma2 = cols["coherence"]
        if np.any((gamma2 <= 0) | (gamma2 > 1)):
            raise ConfigError("must lie in (0, 1]", key=f"{path.name}:coherence")
        sigma = np.abs(G) * np.sqrt(np.maximum(1.0 - gamma2, 1e-6) / gamma2)
    else:
        gamma2 = np.full(len(f), np.nan)
        sigma = np.abs(G)
    if np.any(sigma <= 0):
        raise ConfigError("the response must be nonzero at every line", key=path.name)
    return FRFEstimate(frequency_hz=f, response=G, direct=np.full(len(f), np.nan + 0j), sigma=sigma,
                       coherence=gamma2, averages=0, period=period)
