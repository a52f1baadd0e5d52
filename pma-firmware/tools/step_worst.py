#!/usr/bin/env python3
"""Where the firmware's PMA step spends its instructions, step by step: the
worst steps of the adversarial set, stage by stage.

Runs the PiL adversarial input set (`pma-host-sim pil --adversarial
--no-journey`, the short line; `--route`: the route mode's set with its
previews) with QEMU logging every translated block and every block executed
(`-d in_asm,exec,nochain`, streamed through a FIFO), then splits the block
stream into steps (from the entry of `Link::run_step` to its second SysTick
read, the end of the measured window) and counts each step's instructions:
those inlined into `pma_core::pma::step_impl` by the stage function called
from it, out-of-line callees (`distribute`, `fill`, `mechanical_power_w`, …)
charged to the stage that called them, the rest of `run_step` as `glue`.
Prints the histogram of step counts, the mean per stage and the stages and
source lines of the worst steps. The counts are those of the step counter
of `cargo xtask wcet` within a few instructions (which counts in ticks of 40).

Usage (after `cargo xtask firmware` and `cargo build --release -p
pma-host-sim`), from the repository root:

    python3 pma-firmware/tools/step_worst.py [--route] [--worst 2] [--dump FILE]

Needs qemu-system-arm, llvm-symbolizer and llvm-objdump on PATH. Takes a
few minutes for the plain set (the route mode's set is ten times longer);
not part of CI.
"""

import argparse
import array
import collections
import os
import re
import shutil
import subprocess
import sys
import tempfile

from blocklog import ELF, pil_block_log, require, symbolize


def window(elf):
    """Entry of `run_step` and the address of its second SysTick access
    (`movt rX, #0xE000`: the end of the step's measured window)."""
    dis = subprocess.run(["llvm-objdump", "-d", "--no-show-raw-insn", elf],
                         capture_output=True, text=True, check=True).stdout
    in_rs, start, movts = False, None, []
    for line in dis.splitlines():
        m = re.match(r"^([0-9a-f]+) <(.*)>:", line)
        if m:
            if "run_step" in m.group(2) and "closure" not in m.group(2):
                in_rs = True
                start = start or int(m.group(1), 16)
            elif m.group(2).startswith("_ZN"):
                in_rs = False
            continue
        m = re.match(r"\s+([0-9a-f]+):\s+movt\s+\S+, #57344", line)
        if m and in_rs:
            movts.append(int(m.group(1), 16))
    if start is None or len(movts) < 2:
        sys.exit("step_worst: run_step or its SysTick reads not found")
    return start, movts[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--route", action="store_true", help="the route mode's adversarial set")
    ap.add_argument("--worst", type=int, default=2, help="worst steps to list")
    ap.add_argument("--dump", metavar="FILE",
                    help="write each step's instructions, one line per step: index, total, and the stages")
    args = ap.parse_args()
    require(["qemu-system-arm", "llvm-symbolizer", "llvm-objdump"], "step_worst")
    tmp = tempfile.mkdtemp(prefix="pma-step-worst-")
    elf = os.path.join(tmp, "pma-firmware")
    shutil.copy(ELF, elf)  # a rebuild meanwhile does not change what is symbolised
    start, end = window(elf)
    seq, blocks = array.array("I"), {}
    pil_args = ["--no-journey"]
    pil_args += ["--strategy", "pma-route", "--adversarial-route"] if args.route else ["--adversarial"]
    stdout = pil_block_log(pil_args, elf, seq.append, blocks, "step_worst")
    print("\n".join(l for l in stdout.splitlines() if "instructions" in l))
    addrs = sorted({a for b in blocks.values() for a in b})
    chains = symbolize(elf, addrs, "step_worst")
    label = {}
    for a in addrs:
        names, files = chains[a]
        if any("step_impl" in n for n in names):
            i = max(k for k, n in enumerate(names) if "step_impl" in n)
            f = next((x for x in files if "pma-core/src/" in x), files[0])
            label[a] = ("S", names[i - 1] if i > 0 else "step_impl",
                        f.split("pma-core/src/")[-1].rsplit(":", 1)[0])
        elif any("run_step" in n for n in names):
            label[a] = ("F", "glue", "")
        else:
            label[a] = ("C", names[-1], "")
    steps, inside, stage = [], False, "start"
    for pc in seq:
        for a in blocks.get(pc, []):
            if a == start:
                inside, stage = True, "start"
                steps.append((collections.Counter(), collections.Counter()))
            if a == end:
                inside = False
            if not inside or a not in label:
                continue
            kind, name, line = label[a]
            by_stage, by_line = steps[-1]
            if kind == "S":
                stage = name
                by_stage[stage] += 1
                by_line[line] += 1
            elif kind == "F":
                by_stage["glue"] += 1
            else:
                by_stage[f"{stage} -> {name}"] += 1
                by_line[f"call {name}"] += 1
    tot = [sum(s.values()) for s, _ in steps]
    if args.dump:
        with open(args.dump, "w") as f:
            for i, (s, _) in enumerate(steps):
                stages = " ".join(f"{k.replace(' ', '')}={v}" for k, v in s.most_common())
                f.write(f"{i} {tot[i]} {stages}\n")
    print(f"\n{len(steps)} steps, mean {sum(tot) / len(tot):.0f}, max {max(tot)} instructions")
    hist = collections.Counter(t // 250 * 250 for t in tot)
    print("histogram (from, steps):", ", ".join(f"{k}: {v}" for k, v in sorted(hist.items())))
    mean = collections.Counter()
    for s, _ in steps:
        mean.update(s)
    print("\n| stage (called from step_impl) | mean instructions per step |\n| --- | ---: |")
    for k, v in mean.most_common(20):
        print(f"| {k} | {v / len(steps):.0f} |")
    for r in sorted(range(len(steps)), key=lambda i: -tot[i])[:args.worst]:
        print(f"\nstep {r}: {tot[r]} instructions\n\n| stage | instructions |\n| --- | ---: |")
        for k, v in steps[r][0].most_common(25):
            print(f"| {k} | {v} |")
        print("\n| source line | instructions |\n| --- | ---: |")
        for k, v in steps[r][1].most_common(25):
            print(f"| {k} | {v} |")


if __name__ == "__main__":
    main()
