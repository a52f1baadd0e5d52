#!/usr/bin/env python3
"""Where the DP's replay loses against its plan, per stage and per kind of stage.

Reads the CSVs that the `dp_audit` example writes
(`cargo run --release -p pma-host-sim --example dp_audit -- TRACK VEHICLE START_STOP DIR`)
and prices every stage of the replay against the plan's stage at the
marginal λ that `dp_audit` prints ("marginal λ … kg per unit SOC"):

    loss_k = (fuel_replay_k − λ·ΔSOC_replay_k) − (fuel_plan_k − λ·ΔSOC_plan_k)   [kg]

The replay's stage k runs from its first period in stage k to the first
period of the next stage it enters (the DpChooser's stage by distance), and
the plan's side sums the plan's stages from k up to that next stage: periods
without a choice (gear shifts, the PMA's fallback) and the plan stages the
replay skips count with the stage before them, so that both sides telescope
to the whole journey while the replay's stage only moves forward.

Writes DIR/loss.csv (one row per stage) and prints the sums per kind:
`halt`, `first-gear launch` (Acceleration in gear 1 in the profile),
`acceleration` (other gears), `cruising`, `deceleration`, and per plan
engine state (on/off).

Usage: dp_audit_loss.py DIR LAMBDA_KG_PER_SOC
"""

import collections
import csv
import sys


def main() -> int:
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    d, lam = sys.argv[1], float(sys.argv[2])
    if not lam > 0.0:
        print("LAMBDA_KG_PER_SOC must be > 0", file=sys.stderr)
        return 2
    plan = {int(r["k"]): r for r in csv.DictReader(open(f"{d}/plan.csv"))}
    rec = {int(r["k"]): r for r in csv.DictReader(open(f"{d}/records.csv"))}
    first = {}  # stage -> (fuel_kg, soc) at its first chosen period
    order = []
    last = None
    for r in csv.DictReader(open(f"{d}/periods.csv")):
        last = (float(r["fuel_kg"]), float(r["soc"]))
        if r["chosen"] != "1":
            continue
        k = int(r["k"])
        if k not in first:
            first[k] = last
            order.append(k)
    rows = []
    for i, k in enumerate(order):
        f0, s0 = first[k]
        f1, s1 = first[order[i + 1]] if i + 1 < len(order) else last
        # the plan's stages from k up to the next stage the replay enters
        # (stages the replay skips, e.g. a gear shift without a choice,
        # count with the stage before them)
        k1 = order[i + 1] if i + 1 < len(order) else len(plan)
        span = range(k, max(k1, k + 1))
        p, pn = plan[k], plan.get(span[-1] + 1)
        pf = sum(float(plan[j]["cost_kg"]) for j in span if j in plan)
        pds = (float(pn["soc"]) if pn else float(plan[span[-1]]["soc"])) - float(p["soc"])
        loss = (f1 - f0 - lam * (s1 - s0)) - (pf - lam * pds)
        ev = rec[k]["event"]
        if ev == "Halt":
            kind = "halt"
        elif ev == "Acceleration" and int(rec[k]["gear"]) <= 1:
            kind = "first-gear launch"
        else:
            kind = ev.lower()
        rows.append((k, kind, p["mode"], p["on"], loss, f1 - f0, pf, s1 - s0, pds, s0, float(p["soc"])))
    with open(f"{d}/loss.csv", "w") as out:
        out.write("k,kind,plan_mode,plan_on,loss_kg,fuel_replay_kg,fuel_plan_kg,dsoc_replay,dsoc_plan,soc_replay,soc_plan\n")
        for r in rows:
            out.write(",".join(str(x) for x in r) + "\n")
    by_kind = collections.defaultdict(float)
    by_on = collections.defaultdict(float)
    for r in rows:
        by_kind[r[1]] += r[4]
        by_on[r[3]] += r[4]
    print(f"stages {len(rows)}, total loss {sum(r[4] for r in rows):+.4f} kg at λ {lam} kg per unit SOC")
    for kind, v in sorted(by_kind.items(), key=lambda x: -abs(x[1])):
        print(f"  {kind:18s} {v:+.4f} kg")
    for on, v in sorted(by_on.items()):
        print(f"  plan engines {'on ' if on == '1' else 'off'}   {v:+.4f} kg")
    return 0


if __name__ == "__main__":
    sys.exit(main())
