"""Battery capacity × SOC target on two lines: FC_Cor of the PMA.

A notebook-style study: sweep the capacity of every battery and the SOC
target of the SOC control on the Staudenbahn round trip and on its one-way
half, print the table, and plot FC_Cor over the capacity (one line per SOC
target, one panel per line) when matplotlib is installed.

    python pma-py/examples/battery_sizing.py                 # in-process, every core
    python pma-py/examples/battery_sizing.py --dask 2        # on a 2-worker LocalCluster
    python pma-py/examples/battery_sizing.py --out fc_cor.png

FC_Cor credits the end-SOC difference with λ of eq. (19); each point starts at
its own SOC target, so the runs are compared at (nearly) equal start and end
SOC. Check `soc_end - soc_start` in the table: a run that is not
charge-sustaining is flagged.
"""

from __future__ import annotations

import argparse
import sys

import pma

# %% The study
GRID = {
    "track": ["staudenbahn", "staudenbahn-oneway"],
    "battery_capacity_ah": [45.0, 67.5, 90.0, 135.0],
    "soc_target": [0.45, 0.55, 0.65],
}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dask", type=int, metavar="N", help="run on a LocalCluster of N worker processes")
    ap.add_argument("--dt", type=float, default=pma.DEFAULT_DT_S, help="controller period, s")
    ap.add_argument("--out", default="battery_sizing.png", help="plot file (needs matplotlib)")
    args = ap.parse_args()

    # %% Run the sweep
    if args.dask:
        from distributed import Client, LocalCluster

        with LocalCluster(n_workers=args.dask, threads_per_worker=1) as cluster, Client(cluster) as client:
            rows = pma.sweep(GRID, dt=args.dt, client=client)
    else:
        rows = pma.sweep(GRID, dt=args.dt)

    # %% The table (a DataFrame with pandas, a list of dicts without)
    records = rows.to_dict("records") if hasattr(rows, "to_dict") else rows
    print(f"{'track':<20} {'C A·h':>7} {'SOC_Trg':>7} {'FC_Cor L':>9} {'ΔSOC %':>7}  note")
    for r in records:
        if r["error"]:
            print(f"{r['track']:<20} {r['battery_capacity_ah']:>7.1f} {r['soc_target']:>7.2f}  error: {r['error']}")
            continue
        dsoc = 100 * (r["soc_end"] - r["soc_start"])
        note = "" if abs(dsoc) < 1.0 else "not charge-sustaining (|ΔSOC| ≥ 1 %)"
        print(f"{r['track']:<20} {r['battery_capacity_ah']:>7.1f} {r['soc_target']:>7.2f} "
              f"{r['fc_cor_l']:>9.3f} {dsoc:>+7.2f}  {note}")

    # %% The plot
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no plot (pip install matplotlib)", file=sys.stderr)
        return 0
    fig, axes = plt.subplots(1, len(GRID["track"]), figsize=(10, 4), squeeze=False)
    for ax, track in zip(axes[0], GRID["track"]):
        for target in GRID["soc_target"]:
            pts = [r for r in records if r["track"] == track and r["soc_target"] == target and not r["error"]]
            ax.plot([r["battery_capacity_ah"] for r in pts], [r["fc_cor_l"] for r in pts], "o-",
                    label=f"SOC target {target:.2f}")
        ax.set_title(track)
        ax.set_xlabel("battery capacity per pack, A·h")
        ax.set_ylabel("FC_Cor, L")
        ax.grid(True, alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
