#!/usr/bin/env python3
"""Where a run charges and spends the battery, by the grade of the track.

Reads the 1 Hz CSVs that `run --out DIR` writes (`DIR/STRATEGY.csv`:
`position_m`, `altitude_m`, `soc`, `fuel_l`) and sums, over consecutive
samples, the change of SOC, the fuel and the distance per kind of track
between them: `climb` (altitude gain above GRADE per mille of the distance
driven), `descent` (a loss above it) and `level` (the rest; also the samples
at a halt). The altitude is the track's at the sample's position, so the
grade is the mean over the distance driven in that second.

Usage: soc_by_grade.py CSV [CSV ...] [--grade PERMILLE]   (default 2)
"""

import csv
import sys


def by_grade(path: str, grade_permille: float) -> dict:
    rows = list(csv.DictReader(open(path)))
    out = {k: [0.0, 0.0, 0.0] for k in ("climb", "level", "descent")}
    for a, b in zip(rows, rows[1:]):
        ds = float(b["position_m"]) - float(a["position_m"])
        dh = float(b["altitude_m"]) - float(a["altitude_m"])
        g = 1000.0 * dh / ds if ds > 0.0 else 0.0
        kind = "climb" if g > grade_permille else "descent" if g < -grade_permille else "level"
        acc = out[kind]
        acc[0] += float(b["soc"]) - float(a["soc"])
        acc[1] += float(b["fuel_l"]) - float(a["fuel_l"])
        acc[2] += ds
    return out


def main() -> int:
    args = sys.argv[1:]
    grade = 2.0
    if "--grade" in args:
        i = args.index("--grade")
        try:
            grade = float(args[i + 1])
        except (IndexError, ValueError):
            print("--grade needs a number (per mille)", file=sys.stderr)
            return 2
        if not grade >= 0.0:
            print("--grade must be >= 0", file=sys.stderr)
            return 2
        del args[i : i + 2]
    if not args:
        print(__doc__, file=sys.stderr)
        return 2
    print("| csv | kind | ΔSOC | fuel, L | distance, km |")
    print("| --- | --- | ---: | ---: | ---: |")
    for path in args:
        for kind, (dsoc, fuel, dist) in by_grade(path, grade).items():
            print(f"| {path} | {kind} | {dsoc:+.3f} | {fuel:.2f} | {dist / 1000.0:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
