#!/usr/bin/env python3
"""Where one run's fuel goes beyond another's, by drive event and by leg.

Reads two 1 Hz CSVs that `run --out DIR` writes (`DIR/STRATEGY.csv`) for the
same line and start/stop (e.g. pma-route and dp) and prints, per drive event
(acceleration, cruising, deceleration, halt), for both runs and their
difference A − B: the seconds, the fuel (L), the engine-seconds (engines on ×
s), the engine starts, the engines' energy (kWh), the MGs' motoring and
generating energy (kWh), the change of SOC, and the fuel of engine-seconds
below LOW kW per engine (default 50: starts, idling). Then per leg (from one
departure to the next) the differences A − B of fuel and SOC in acceleration
and cruising, and the exchange rates over the legs: where A's accelerations
draw more SOC than B's, the fuel A saves there per SOC point; where A's
cruising raises the SOC more than B's, the fuel it pays there per SOC point.
With the column `charge_factor` in A (pma, pma-route), the charge factor ϱ
weighted by the MGs' motoring energy in accelerations with the engines on.

Usage: fuel_by_event.py A.csv B.csv [--low KW]
"""

import csv
import sys

EVENTS = ("acceleration", "cruising", "deceleration", "halt")
NEEDED = ("drive_event", "engines_on", "engine_power_w", "mg_power_w", "soc", "fuel_l")


def load(path: str) -> list:
    try:
        rows = list(csv.DictReader(open(path)))
    except OSError as e:
        raise SystemExit(f"{path}: {e}")
    if len(rows) < 2:
        raise SystemExit(f"{path}: fewer than two samples")
    missing = [c for c in NEEDED if c not in rows[0]]
    if missing:
        raise SystemExit(f"{path}: missing columns {', '.join(missing)}")
    return rows


def by_event(rows: list, low_w: float) -> dict:
    keys = ("s", "fuel", "eng_s", "starts", "e_eng", "e_mot", "e_gen", "dsoc", "low_fuel")
    out = {ev: dict.fromkeys(keys, 0.0) for ev in EVENTS}
    for a, b in zip(rows, rows[1:]):
        ev = a["drive_event"]
        if ev not in out:
            raise SystemExit(f"unknown drive event {ev!r}")
        d = out[ev]
        n, m = int(a["engines_on"]), int(b["engines_on"])
        df = float(b["fuel_l"]) - float(a["fuel_l"])
        pe, pm = float(a["engine_power_w"]), float(a["mg_power_w"])
        d["s"] += 1
        d["fuel"] += df
        d["eng_s"] += n
        d["starts"] += max(m - n, 0)
        d["e_eng"] += pe / 3.6e6
        d["e_mot" if pm > 0 else "e_gen"] += pm / 3.6e6
        d["dsoc"] += float(b["soc"]) - float(a["soc"])
        if n > 0 and pe / n < low_w:
            d["low_fuel"] += df
    return out


def legs(rows: list) -> list:
    """Fuel and SOC change of acceleration and cruising per leg."""
    out, cur, prev = [], None, "halt"
    for a, b in zip(rows, rows[1:]):
        ev = a["drive_event"]
        if ev != "halt" and prev == "halt":
            cur = {"x": float(a.get("position_m", "nan")), "fa": 0.0, "fc": 0.0, "sa": 0.0, "sc": 0.0}
            out.append(cur)
        prev = ev
        if cur is None or ev not in ("acceleration", "cruising"):
            continue
        k = "a" if ev == "acceleration" else "c"
        cur["f" + k] += float(b["fuel_l"]) - float(a["fuel_l"])
        cur["s" + k] += float(b["soc"]) - float(a["soc"])
    return out


def main() -> int:
    args = sys.argv[1:]
    low_kw = 50.0
    if "--low" in args:
        i = args.index("--low")
        try:
            low_kw = float(args[i + 1])
        except (IndexError, ValueError):
            print("--low needs a number (kW per engine)", file=sys.stderr)
            return 2
        if not low_kw >= 0.0:
            print("--low must be >= 0", file=sys.stderr)
            return 2
        del args[i : i + 2]
    if len(args) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    ra, rb = load(args[0]), load(args[1])
    ea, eb = by_event(ra, low_kw * 1e3), by_event(rb, low_kw * 1e3)
    print(f"A {args[0]}: fuel {float(ra[-1]['fuel_l']):.3f} L, SOC end {float(ra[-1]['soc']):.4f}")
    print(f"B {args[1]}: fuel {float(rb[-1]['fuel_l']):.3f} L, SOC end {float(rb[-1]['soc']):.4f}")
    names = {
        "s": "seconds",
        "fuel": "fuel L",
        "eng_s": "engine-s",
        "starts": "starts",
        "e_eng": "engines kWh",
        "e_mot": "MG motor kWh",
        "e_gen": "MG gen kWh",
        "dsoc": "dSOC",
        "low_fuel": f"fuel <{low_kw:g} kW/eng L",
    }
    for ev in EVENTS:
        print(ev)
        for k, name in names.items():
            x, y = ea[ev][k], eb[ev][k]
            print(f"  {name:20s} A {x:10.3f}  B {y:10.3f}  A-B {x - y:+9.3f}")
    la, lb = legs(ra), legs(rb)
    if len(la) != len(lb):
        print(f"legs differ ({len(la)} against {len(lb)}): not compared")
        return 0
    print("leg   x_m    dfuel_acc  dsoc_acc  dfuel_cru  dsoc_cru   (A - B)")
    boost_f = boost_s = chg_f = chg_s = 0.0
    for i, (a, b) in enumerate(zip(la, lb)):
        dfa, dsa = a["fa"] - b["fa"], a["sa"] - b["sa"]
        dfc, dsc = a["fc"] - b["fc"], a["sc"] - b["sc"]
        print(f"{i:3d} {a['x']:7.0f}  {dfa:+9.3f} {dsa:+9.4f}  {dfc:+9.3f} {dsc:+9.4f}")
        if dsa < 0.0:
            boost_f, boost_s = boost_f + dfa, boost_s + dsa
        if dsc > 0.0:
            chg_f, chg_s = chg_f + dfc, chg_s + dsc
    if boost_s < 0.0:
        print(f"A's accelerations drawing more SOC: {-boost_f:.3f} L saved for {-100 * boost_s:.2f} SOC points"
              f" = {boost_f / boost_s / 100:.3f} L per point")
    if chg_s > 0.0:
        print(f"A's cruising raising the SOC more: {chg_f:.3f} L paid for {100 * chg_s:.2f} SOC points"
              f" = {chg_f / chg_s / 100:.3f} L per point")
    if "charge_factor" in ra[0]:
        w = s = 0.0
        for a in ra:
            pm = float(a["mg_power_w"])
            if a["drive_event"] == "acceleration" and int(a["engines_on"]) > 0 and pm > 0 and a["charge_factor"]:
                w += pm
                s += pm * float(a["charge_factor"])
        if w > 0.0:
            print(f"A's charge factor weighted by the MG motoring in accelerations with the engines on: {s / w:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
