"""Checks pma.fmu and pma_plant.fmu with FMPy, then runs them as a closed
loop and compares with `pma-host-sim run`.

1. `fmpy.validation.validate_fmu` on both FMUs: no problem may be reported.
2. A co-simulation master that knows nothing of the project but the variable
   names: every controller input is taken from the plant output of the same
   name, every plant input from the controller output of the same name;
   per communication step (the controller period, read from the default
   experiment): plant outputs -> controller inputs, controller doStep,
   controller outputs -> plant inputs, plant doStep; until the plant reports
   `finished`.
3. The controller outputs of every step against the host run's trace
   (`pma-host-sim run --trace`), bit for bit; fuel and end SOC against the
   host run's summary JSON.

Usage: check_fmus.py PMA_FMU PLANT_FMU HOST_TRACE HOST_SUMMARY_JSON [--json OUT]
Exit status 0 when everything holds, 1 otherwise.
"""

import json
import shutil
import sys
import time

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2Boolean, fmi2Integer, fmi2Real, fmi2True, fmi2ValueReference
from fmpy.validation import validate_fmu


def load(path, name):
    """Extracts an FMU and instantiates it; returns (slave, description, dir)."""
    md = read_model_description(path)
    unzipdir = extract(path)
    slave = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzipdir,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName=name,
    )
    slave.instantiate()
    return slave, md, unzipdir


def by_type(variables):
    """Splits variables by base type: {type: ([value references], [names])}."""
    out = {}
    for v in variables:
        refs, names = out.setdefault(v.type, ([], []))
        refs.append(v.valueReference)
        names.append(v.name)
    return out


def main(argv):
    if len(argv) < 5:
        print(__doc__)
        return 2
    pma_path, plant_path, trace_path, summary_path = argv[1:5]
    json_out = argv[argv.index("--json") + 1] if "--json" in argv else None
    ok = True
    results = {}

    # 1. validation
    for path in (pma_path, plant_path):
        problems = validate_fmu(path)
        results[f"validate {path}"] = problems
        print(f"validate_fmu({path}): {len(problems)} problem(s)")
        for p in problems:
            print(f"  - {p}")
        ok &= not problems

    # 2. the closed loop, by name only
    ctl, ctl_md, ctl_dir = load(pma_path, "pma")
    plant, plant_md, plant_dir = load(plant_path, "plant")
    ctl_in = [v for v in ctl_md.modelVariables if v.causality == "input"]
    ctl_out = [v for v in ctl_md.modelVariables if v.causality == "output"]
    plant_out = {v.name: v for v in plant_md.modelVariables if v.causality == "output"}
    plant_in = {v.name: v for v in plant_md.modelVariables if v.causality == "input"}
    missing = [v.name for v in ctl_in if v.name not in plant_out]
    if missing:
        print(f"controller inputs without a plant output of that name: {missing}")
        return 1
    # measurements: plant output -> controller input; commands: controller output -> plant input
    meas = {t: (refs, [plant_out[n].valueReference for n in names])
            for t, (refs, names) in by_type(ctl_in).items()}
    cmds_vars = [v for v in ctl_out if v.name in plant_in]
    cmds = {t: (refs, [plant_in[n].valueReference for n in names])
            for t, (refs, names) in by_type(cmds_vars).items()}
    out_groups = by_type(ctl_out)
    finished_vr = [plant_out["finished"].valueReference]
    end_vrs = [plant_out[n].valueReference for n in ("fuel_kg", "fuel_l", "soc_mean")]

    h = float(ctl_md.defaultExperiment.stepSize)
    for s in (ctl, plant):
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()

    # FMU2Slave's low-level fmi2* calls on buffers allocated once: a value
    # read from one FMU is written to the other from the same buffer.
    def buffers(pairs):
        out = []
        for ty, (src_refs, dst_refs) in pairs:
            n = len(src_refs)
            c_ty = fmi2Real if ty == "Real" else fmi2Integer
            out.append((ty, n, (fmi2ValueReference * n)(*src_refs),
                        (fmi2ValueReference * n)(*dst_refs), (c_ty * n)()))
        return out

    to_ctl = buffers((ty, (pr, cr)) for ty, (cr, pr) in meas.items())  # plant -> controller
    to_plant = buffers(cmds.items())  # controller outputs -> plant inputs
    record = buffers((ty, (refs, refs)) for ty, (refs, _) in out_groups.items())
    record.sort(key=lambda b: ("Real", "Integer", "Boolean").index(b[0]))
    out_names = [n for t in ("Real", "Integer", "Boolean") for n in out_groups.get(t, ([], []))[1]]
    get = {"Real": "fmi2GetReal", "Integer": "fmi2GetInteger", "Boolean": "fmi2GetBoolean"}
    put = {"Real": "fmi2SetReal", "Integer": "fmi2SetInteger", "Boolean": "fmi2SetBoolean"}
    finished_ref = (fmi2ValueReference * 1)(plant_out["finished"].valueReference)
    finished = (fmi2Boolean * 1)()
    c, p = ctl.component, plant.component
    ctl_get = [(getattr(ctl, get[ty]), n, refs, buf) for ty, n, refs, _, buf in record]
    moves = [(getattr(plant, get[ty]), getattr(ctl, put[ty]), n, src, dst, buf)
             for ty, n, src, dst, buf in to_ctl]
    moves_back = [(getattr(ctl, get[ty]), getattr(plant, put[ty]), n, src, dst, buf)
                  for ty, n, src, dst, buf in to_plant]
    recorded = [[] for _ in record]

    t = 0.0
    steps = 0
    t0 = time.perf_counter()
    plant.fmi2GetBoolean(p, finished_ref, 1, finished)
    while not finished[0]:
        for g, s_, n, src, dst, buf in moves:
            g(p, src, n, buf)
            s_(c, dst, n, buf)
        ctl.fmi2DoStep(c, t, h, fmi2True)
        for (g, n, refs, buf), rec in zip(ctl_get, recorded):
            g(c, refs, n, buf)
            rec.append(bytes(buf))
        for g, s_, n, src, dst, buf in moves_back:
            g(c, src, n, buf)
            s_(p, dst, n, buf)
        plant.fmi2DoStep(p, t, h, fmi2True)
        steps += 1
        t = steps * h
        plant.fmi2GetBoolean(p, finished_ref, 1, finished)
        if steps % 50000 == 0:
            print(f"  {steps} steps, t = {t:.0f} s, {time.perf_counter() - t0:.0f} s wall", flush=True)
    wall = time.perf_counter() - t0
    fuel_kg, fuel_l, soc_end = plant.getReal(end_vrs)
    for s in (ctl, plant):
        s.terminate()
        s.freeInstance()
    shutil.rmtree(ctl_dir, ignore_errors=True)
    shutil.rmtree(plant_dir, ignore_errors=True)
    columns = []
    for (ty, n, _, _, _), rec in zip(record, recorded):
        dtype = "<f8" if ty == "Real" else "<i4"
        columns.append(np.frombuffer(b"".join(rec), dtype=dtype).reshape(-1, n).astype("<f8"))
    fmu = np.hstack(columns)
    print(f"closed loop of the two FMUs: {steps} steps ({t:.2f} s simulated) in {wall:.1f} s wall")

    # 3. against the host run
    data = open(trace_path, "rb").read()
    nl = data.index(b"\n")
    host_names = data[:nl].decode().split(",")
    host = np.frombuffer(data[nl + 1:], dtype="<f8").reshape(-1, len(host_names))
    order = [host_names.index(n) for n in out_names]
    host = host[:, order]
    same_len = host.shape[0] == fmu.shape[0]
    n = min(host.shape[0], fmu.shape[0])
    diff = fmu[:n].view(np.uint64) != host[:n].view(np.uint64)
    bad_steps = np.flatnonzero(diff.any(axis=1))
    print(f"steps: FMUs {fmu.shape[0]}, host {host.shape[0]}")
    print(f"controller outputs ({len(out_names)} per step): {len(bad_steps)} step(s) not bit-identical")
    if len(bad_steps):
        k = int(bad_steps[0])
        cols = [out_names[j] for j in np.flatnonzero(diff[k])]
        print(f"  first at step {k}: {cols[:8]}")
    summary = json.load(open(summary_path))
    ends = {
        "fuel_kg": (fuel_kg, summary["fuel_kg"]),
        "fuel_l": (fuel_l, summary["fuel_l"]),
        "soc_end": (soc_end, summary["soc_end"]),
    }
    for k, (a, b) in ends.items():
        print(f"{k}: FMUs {a!r}, host {b!r}, {'equal' if a == b else 'DIFFERENT'}")
    ok &= same_len and not len(bad_steps) and all(a == b for a, b in ends.values())
    results.update({
        "steps_fmu": int(fmu.shape[0]),
        "steps_host": int(host.shape[0]),
        "outputs_per_step": len(out_names),
        "steps_not_bit_identical": int(len(bad_steps)),
        "fuel_kg": [fuel_kg, summary["fuel_kg"]],
        "soc_end": [soc_end, summary["soc_end"]],
        "closed_loop_wall_s": wall,
        "ok": bool(ok),
    })
    if json_out:
        with open(json_out, "w") as f:
            json.dump(results, f, indent=2)
    print("fmu check: " + ("passed" if ok else "FAILED"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
