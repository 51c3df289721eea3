"""The base gyro's feed-forward with a wrong T_o and a noisier base gyro, on a trade-off's designs.

    PYTHONPATH=src python docs/base_sensor_sensitivity.py TRADEOFF_DIR [--gm 6]

reads the designs that ``gimbalstab tradeoff --sensors gyro,gyro+base`` wrote into
TRADEOFF_DIR/designs, runs each family's ``gyro+base`` design at the demanded margin, at each
delay, on the test seeds 101-104 of 20 s with the feed-forward's T_o at 0.7, 1 and 1.3 times the
truth's and the base gyro's noise sd at 1, 3 and 10 times the preset's (its psd at 1, 9 and 100
times), and the ``gyro`` design without the sensor; prints the table and writes
docs/base_sensor_sensitivity.json (docs/base-sensor.md quotes it).
"""

from __future__ import annotations

import argparse
import dataclasses
import warnings
from pathlib import Path

from gimbalstab.config import load_scenario
from gimbalstab.config.design_file import load_design
from gimbalstab.report.jsonio import write_json
from gimbalstab.tuning.evaluate import DEFAULT_TEST_SEEDS, evaluate_seeds
from gimbalstab.tuning.tradeoff import TRADEOFF_DESIGNS, design_file_name

VARIANTS = {  # name -> [base_gyro] keys over the preset's (coulomb_torque as a multiple of the truth's)
    "nominal": {},
    "T_o 0.7x": {"coulomb_scale": 0.7},
    "T_o 1.3x": {"coulomb_scale": 1.3},
    "noise 3x": {"psd_scale": 9.0},
    "noise 10x": {"psd_scale": 100.0},
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("tradeoff", type=Path)
    parser.add_argument("--gm", type=float, default=6.0)
    parser.add_argument("--out", type=Path, default=Path(__file__).with_name("base_sensor_sensitivity.json"))
    args = parser.parse_args()
    warnings.simplefilter("ignore")  # the brassboard's near-Nyquist ConfigWarning
    base = load_scenario()
    seeds = DEFAULT_TEST_SEEDS[:4]
    rows = []
    for delay in (0.0, base.sampling.period):
        s0 = dataclasses.replace(base, sampling=dataclasses.replace(base.sampling, delay=delay))
        for family in ("lqg", "pi-notch", "hinf"):
            folder = args.tradeoff / TRADEOFF_DESIGNS
            with_base = folder / design_file_name(family, delay=delay, gain_margin_db=args.gm, sensors="gyro+base")
            without = folder / design_file_name(family, delay=delay, gain_margin_db=args.gm)
            if not with_base.exists():
                continue
            row: dict[str, object] = {"family": family, "delay": delay, "gain_margin_db": args.gm}
            if without.exists():
                row["no sensor"] = evaluate_seeds(load_design(without).form, scenario=s0, seeds=seeds).to_dict()
            form = load_design(with_base).form
            for name, v in VARIANTS.items():
                b = base.base_gyro
                keys = {"enabled": True, "psd": b.psd * v.get("psd_scale", 1.0)}
                if "coulomb_scale" in v:
                    keys["coulomb_torque"] = base.friction.coulomb_torque * v["coulomb_scale"]
                s = dataclasses.replace(s0, base_gyro=dataclasses.replace(b, **keys))
                row[name] = evaluate_seeds(form, scenario=s, seeds=seeds).to_dict()
            rows.append(row)
            cells = "  ".join(f"{k} {float(r['mean']) * 1e3:.3f}" for k, r in row.items() if isinstance(r, dict))
            print(f"{family:8s} delay {delay * 1e3:g} ms: {cells} (mrad/s, mean over seeds {seeds})")
    write_json(args.out, {"gain_margin_db": args.gm, "test_seeds": list(seeds), "duration": base.simulation.duration,
                          "tradeoff": str(args.tradeoff), "rows": rows})
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
