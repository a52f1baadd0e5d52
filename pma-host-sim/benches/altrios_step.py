#!/usr/bin/env python3
"""Same-session step time: pma's closed loop against NREL ALTRIOS 1.1.0.

Optional, not in CI (issue 16): ALTRIOS is not a dependency of the
workspace. Set it up once in a venv of its own:

    python3 -m venv /tmp/altrios && /tmp/altrios/bin/pip install altrios==1.1.0
    cargo build --release -p pma-host-sim
    taskset -c 1 /tmp/altrios/bin/python pma-host-sim/benches/altrios_step.py target/release/pma-host-sim

Both simulations run in this process's session on the same core (pin the
script with `taskset`; the pma runs inherit the pinning), each `--runs`
times; the figure is the best CPU time per step (user + system, which a
shared machine inflates less than wall time).

* pma: `run --strategy pma` on the default journey (the Staudenbahn,
  Ts = 10 ms); CPU time of the child process (`getrusage`), steps from
  the run's JSON (`steps`).
* ALTRIOS: `SpeedLimitTrainSim.walk_timed_path` of a freight train of
  100 manifest cars with a consist of one hybrid locomotive
  (`Locomotive.default_hybrid_electric_loco()`, its rule-based
  power-train control, no candidate search) over the bundled
  Taconite network from Minneapolis to Superior, history saving off;
  CPU time of the call (`time.process_time`), steps from the simulation
  state's step counter `i` (ALTRIOS steps 1 s).

The two steps do different work (pma: 64 candidate splits, two power
units with torque converter, gearbox and battery; ALTRIOS: a train of
101 vehicles with one locomotive); the ratio says what a study pays per
step, not which model is faster per unit of physics.
"""

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time


def pma_step_us(binary: str, runs: int) -> tuple[float, int]:
    """Best CPU time per closed-loop step of `run --strategy pma`, µs."""
    best = float("inf")
    steps = 0
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "run.json")
        for _ in range(runs):
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            subprocess.run(
                [binary, "run", "--strategy", "pma", "--json", out],
                check=True,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu_s = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
            with open(out, encoding="utf-8") as f:
                steps = int(json.load(f)["steps"])
            best = min(best, cpu_s)
    return 1e6 * best / steps, steps


def altrios_step_us(runs: int) -> tuple[float, int]:
    """Best CPU time per step of ALTRIOS's one-hybrid-locomotive train, µs."""
    import altrios as alt

    root = alt.resources_root()
    train = alt.TrainConfig(
        rail_vehicles=[
            alt.RailVehicle.from_file(root / "rolling_stock/Manifest_Loaded.yaml"),
            alt.RailVehicle.from_file(root / "rolling_stock/Manifest_Empty.yaml"),
        ],
        n_cars_by_type={"Manifest_Loaded": 50, "Manifest_Empty": 50},
        train_length_meters=None,
        train_mass_kilograms=None,
    )
    consist = alt.Consist([alt.Locomotive.default_hybrid_electric_loco()], None)
    builder = alt.TrainSimBuilder(
        train_id="0",
        origin_id="Minneapolis",
        destination_id="Superior",
        train_config=train,
        loco_con=consist,
    )
    network = alt.Network.from_file(root / "networks/Taconite-NoBalloon.yaml")
    locations = alt.import_locations(root / "networks/default_locations.csv")
    template = builder.make_speed_limit_train_sim(location_map=locations, save_interval=None)
    est_times, _ = alt.make_est_times(template, network)
    path = next(
        iter(alt.run_dispatch(network, alt.SpeedLimitTrainSimVec([template]), [est_times], False, False))
    )
    best = float("inf")
    steps = 0
    for _ in range(runs):
        sim = template.copy()
        t0 = time.process_time()
        sim.walk_timed_path(network=network, timed_path=path)
        cpu_s = time.process_time() - t0
        steps = int(sim.to_pydict()["state"]["i"])
        if steps <= 0:
            sys.exit("ALTRIOS: the simulation took no step")
        best = min(best, cpu_s)
    return 1e6 * best / steps, steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("binary", help="path to the release pma-host-sim binary")
    ap.add_argument("--runs", type=int, default=5, help="runs of each, best taken (default 5)")
    a = ap.parse_args()
    if a.runs < 1:
        ap.error("--runs must be at least 1")
    if not os.access(a.binary, os.X_OK):
        ap.error(f"{a.binary}: not an executable (cargo build --release -p pma-host-sim)")
    try:
        import altrios  # noqa: F401
    except ImportError:
        sys.exit("altrios is not installed here: pip install altrios==1.1.0 (see this script's docstring)")
    cores = sorted(os.sched_getaffinity(0))
    pma_us, pma_steps = pma_step_us(a.binary, a.runs)
    alt_us, alt_steps = altrios_step_us(a.runs)
    print(f"cores {cores}, best of {a.runs} runs each, CPU time per step")
    print("| simulation | steps | µs per step |")
    print("| --- | ---: | ---: |")
    print(f"| pma closed loop, default journey, Ts = 10 ms | {pma_steps} | {pma_us:.3f} |")
    print(f"| ALTRIOS 1.1.0, one hybrid locomotive, Δt = 1 s | {alt_steps} | {alt_us:.3f} |")
    print(f"ratio ALTRIOS / pma: {alt_us / pma_us:.2f}")


if __name__ == "__main__":
    main()
