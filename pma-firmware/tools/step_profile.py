#!/usr/bin/env python3
"""Where the firmware's PMA step spends its instructions, and a cycle estimate.

Runs the PiL adversarial input set (`pma-host-sim pil --adversarial
--no-journey`, the short line) with QEMU logging every translated block and
every block executed (`-d in_asm,exec,nochain`, streamed through a FIFO and
counted here, nothing stored), then:

1. counts the instructions executed inside `pma_core::pma::step_impl` (its
   inlined stages) per adversarial step, attributed to the stage function
   called from `step_impl` and to the pma-core source file (llvm-symbolizer
   on the release ELF's debug information);
2. estimates cycles with llvm-mca's Cortex-M4 model: every executed block is
   one llvm-mca code region (`-mcpu=cortex-m4`, 100 iterations, steady
   state), weighted by how often it ran; calls out of the step are counted
   as one instruction (llvm-mca cannot model them). The ratio cycles /
   instructions (CPI) turns the step's instruction counts of `cargo xtask
   wcet` into cycles and µs at 180 MHz. The model assumes zero-wait-state
   memory (on the STM32F446 at 180 MHz: the ART accelerator's hits).

Usage (after `cargo xtask firmware` and `cargo build --release -p
pma-host-sim`), from the repository root:

    python3 pma-firmware/tools/step_profile.py [--mhz 180]

Needs qemu-system-arm, llvm-symbolizer and llvm-mca on PATH. Takes about
2 minutes on these machines (QEMU's block log is slow); not part of CI.
"""

import argparse
import collections
import os
import re
import subprocess
import sys
import tempfile

from blocklog import ELF, HOST, pil_block_log, require, symbolize


def disassembly():
    """Instruction text by address (llvm-objdump), branch targets replaced
    by one label (llvm-mca ignores where a branch goes)."""
    out = subprocess.run(
        ["llvm-objdump", "-d", "--no-show-raw-insn", ELF],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    txt = {}
    for line in out.splitlines():
        m = re.match(r"\s+([0-9a-f]+):\s+(\S.*)$", line)
        if m:
            t = m.group(2).split("@")[0].strip()
            t = re.sub(r"0x[0-9a-f]+ <[^>]*>", "Ltgt", t).replace("\t", " ")
            if re.match(r"^blx? ", t):
                t = "nop"  # a call: one instruction here, its callee not modelled
            txt[int(m.group(1), 16)] = t
    return txt


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--mhz", type=float, default=180.0, help="core clock, MHz")
    args = ap.parse_args()
    require(["qemu-system-arm", "llvm-symbolizer", "llvm-mca", "llvm-objdump"], "step_profile")
    for path in [ELF, HOST]:
        if not os.path.isfile(path):
            sys.exit(f"step_profile: {path} missing (build it first, see --help)")
    counts, blocks = collections.Counter(), {}

    def hit(pc):
        counts[pc] += 1

    print("step_profile: PiL adversarial set under QEMU's block log …", file=sys.stderr)
    stdout = pil_block_log(["--adversarial", "--no-journey"], ELF, hit, blocks, "step_profile")
    m = re.search(r"adversarial set\s+(\d+) steps.*?max (\d+) instructions.*?mean (\d+)", stdout)
    if not m:
        sys.exit("step_profile: no adversarial summary in the PiL output")
    steps, worst, mean = int(m.group(1)), int(m.group(2)), int(m.group(3))

    per_addr = collections.Counter()
    for pc, c in counts.items():
        for a in blocks.get(pc, []):
            per_addr[a] += c
    chains = symbolize(ELF, sorted(per_addr), "step_profile")
    in_step = {a for a, (names, _) in chains.items() if any("step_impl" in n for n in names)}
    by_stage, by_file = collections.Counter(), collections.Counter()
    for a in in_step:
        names, files = chains[a]
        i = max(k for k, n in enumerate(names) if "step_impl" in n)
        by_stage[names[i - 1] if i > 0 else "step_impl"] += per_addr[a]
        f = next((x for x in files if "pma-core/src/" in x), files[0])
        by_file[f.split("pma-core/src/")[-1].rsplit(":", 2)[0]] += per_addr[a]
    total = sum(by_stage.values())
    print(f"\nInstructions inside `step_impl` (its inlined stages), adversarial set, "
          f"{steps} steps: {total / steps:.0f} per step (the step counter's mean, "
          f"calls included: {mean}; worst {worst})\n")
    print("| stage (called from step_impl) | instructions per step | share |")
    print("| --- | ---: | ---: |")
    for name, c in by_stage.most_common(12):
        print(f"| {name} | {c / steps:.0f} | {100 * c / total:.1f} % |")
    print("\n| pma-core source file | instructions per step | share |")
    print("| --- | ---: | ---: |")
    for name, c in by_file.most_common(12):
        print(f"| {name} | {c / steps:.0f} | {100 * c / total:.1f} % |")

    txt = disassembly()
    regions = [
        (pc, c, [txt[a] for a in blocks[pc]])
        for pc, c in counts.items()
        if pc in blocks and all(a in in_step and a in txt for a in blocks[pc])
    ]
    src = [".syntax unified", ".thumb", "Ltgt:"]
    for pc, _, ins in regions:
        src += [f"# LLVM-MCA-BEGIN r{pc:x}", *ins, f"# LLVM-MCA-END r{pc:x}"]
    mca_in = os.path.join(tempfile.mkdtemp(prefix="pma-step-profile-"), "blocks.s")
    with open(mca_in, "w") as f:
        f.write("\n".join(src) + "\n")
    out = subprocess.run(
        ["llvm-mca", "-mtriple=thumbv7em-none-eabihf", "-mcpu=cortex-m4",
         "-iterations=100", mca_in],
        capture_output=True,
        text=True,
    )
    if out.returncode != 0:
        sys.exit(f"step_profile: llvm-mca failed:\n{out.stderr[:2000]}")
    cyc = {}
    for part in re.split(r"\[\d+\] Code Region - ", out.stdout)[1:]:
        name = part.split("\n")[0].strip()
        m = re.search(r"Total Cycles:\s+(\d+)", part)
        if m:
            cyc[name] = int(m.group(1)) / 100
    ins_n = sum(len(i) * c for pc, c, i in regions if f"r{pc:x}" in cyc)
    cyc_n = sum(cyc[f"r{pc:x}"] * c for pc, c, i in regions if f"r{pc:x}" in cyc)
    cpi = cyc_n / ins_n
    print(f"\nllvm-mca (-mcpu=cortex-m4) over the executed blocks of the step: "
          f"{cyc_n / steps:.0f} cycles for {ins_n / steps:.0f} instructions per step, "
          f"CPI {cpi:.2f}\n")
    print(f"| figure | instructions | estimated cycles | µs at {args.mhz:.0f} MHz |")
    print("| --- | ---: | ---: | ---: |")
    for what, n in [("PMA step, worst case (adversarial)", worst), ("PMA step, mean (adversarial)", mean)]:
        print(f"| {what} | {n} | {n * cpi:.0f} | {n * cpi / args.mhz:.1f} |")


if __name__ == "__main__":
    main()
