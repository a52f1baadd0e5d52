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
10 minutes (QEMU's block log is slow); not part of CI.
"""

import argparse
import collections
import os
import re
import subprocess
import sys
import tempfile
import threading

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
ELF = os.path.join(
    ROOT, "pma-firmware/target/thumbv7em-none-eabihf/release/pma-firmware"
)
HOST = os.path.join(ROOT, "target/release/pma-host-sim")
TRACK = os.path.join(ROOT, "pma-firmware/pil/short-line.toml")


def need(tool):
    for d in os.environ.get("PATH", "").split(os.pathsep):
        if os.access(os.path.join(d, tool), os.X_OK):
            return
    sys.exit(f"step_profile: `{tool}` not found on PATH")


def read_log(fifo, counts, blocks):
    """Counts executed blocks (`Trace` lines) and records each block's
    instruction addresses (`IN:` listings) from QEMU's log."""
    cur = None
    with open(fifo, "r", errors="replace") as f:
        for line in f:
            if line.startswith("Trace"):
                m = re.search(r"/([0-9a-f]{8})/", line)
                if m:
                    counts[int(m.group(1), 16)] += 1
            elif line.startswith("IN:"):
                cur = []
            elif cur is not None and line.startswith("0x"):
                cur.append(int(line.split(":")[0], 16))
            elif cur and not line.strip():
                blocks.setdefault(cur[0], cur)
                cur = None


def symbolize(addrs):
    """Inlining chains (function names, source files) of each address."""
    out = subprocess.run(
        ["llvm-symbolizer", f"--obj={ELF}", "--inlining=true", "--functions=short"],
        input="\n".join(hex(a) for a in addrs),
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    chains = out.strip("\n").split("\n\n")
    if len(chains) != len(addrs):
        sys.exit("step_profile: llvm-symbolizer returned an unexpected listing")
    res = {}
    for a, c in zip(addrs, chains):
        ls = c.split("\n")
        res[a] = (ls[0::2], ls[1::2])
    return res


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
    for tool in ["qemu-system-arm", "llvm-symbolizer", "llvm-mca", "llvm-objdump"]:
        need(tool)
    for path in [ELF, HOST]:
        if not os.path.isfile(path):
            sys.exit(f"step_profile: {path} missing (build it first, see --help)")
    tmp = tempfile.mkdtemp(prefix="pma-step-profile-")
    fifo = os.path.join(tmp, "qemu.log")
    os.mkfifo(fifo)
    wrapper = os.path.join(tmp, "qemu.sh")
    with open(wrapper, "w") as f:
        f.write(f'#!/bin/sh\nexec qemu-system-arm "$@" -d in_asm,exec,nochain -D {fifo}\n')
    os.chmod(wrapper, 0o755)
    counts, blocks = collections.Counter(), {}
    reader = threading.Thread(target=read_log, args=(fifo, counts, blocks))
    reader.start()
    json_path = os.path.join(tmp, "pil.json")
    print("step_profile: PiL adversarial set under QEMU's block log …", file=sys.stderr)
    pil = subprocess.run(
        [HOST, "pil", "--track", TRACK, "--adversarial", "--no-journey",
         "--firmware", ELF, "--qemu", wrapper, "--json", json_path],
        capture_output=True,
        text=True,
    )
    reader.join()
    if pil.returncode != 0:
        sys.exit(f"step_profile: the PiL run failed:\n{pil.stderr}")
    m = re.search(r"adversarial set\s+(\d+) steps.*?max (\d+) instructions.*?mean (\d+)", pil.stdout)
    if not m:
        sys.exit("step_profile: no adversarial summary in the PiL output")
    steps, worst, mean = int(m.group(1)), int(m.group(2)), int(m.group(3))

    per_addr = collections.Counter()
    for pc, c in counts.items():
        for a in blocks.get(pc, []):
            per_addr[a] += c
    chains = symbolize(sorted(per_addr))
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
    mca_in = os.path.join(tmp, "blocks.s")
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
