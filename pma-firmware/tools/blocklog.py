"""QEMU's block log of the firmware's PiL run, shared by `step_profile.py`
and `step_worst.py` (not a tool of its own).

`pil_block_log` runs `pma-host-sim pil` with QEMU logging every translated
block and every block executed (`-d in_asm,exec,nochain`), streamed
through a FIFO and read here as it comes (nothing stored on disk): each
executed block's start address goes to `on_exec`, each translated block's
instruction addresses into `blocks` (start address → addresses).
`symbolize` gives the inlining chain of each address from the ELF's debug
information (llvm-symbolizer).
"""

import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
ELF = os.path.join(ROOT, "pma-firmware/target/thumbv7em-none-eabihf/release/pma-firmware")
HOST = os.path.join(ROOT, "target/release/pma-host-sim")
TRACK = os.path.join(ROOT, "pma-firmware/pil/short-line.toml")


def require(tools, who):
    """Exits with a message naming the first of `tools` not on PATH."""
    for tool in tools:
        if shutil.which(tool) is None:
            sys.exit(f"{who}: `{tool}` not found on PATH")


def _read_log(fifo, on_exec, blocks):
    cur = None
    with open(fifo, "r", errors="replace") as f:
        for line in f:
            if line.startswith("Trace"):
                m = re.search(r"/([0-9a-f]{8})/", line)
                if m:
                    on_exec(int(m.group(1), 16))
            elif line.startswith("IN:"):
                cur = []
            elif cur is not None and line.startswith("0x"):
                cur.append(int(line.split(":")[0], 16))
            elif cur and not line.strip():
                blocks.setdefault(cur[0], cur)
                cur = None


def pil_block_log(pil_args, elf, on_exec, blocks, who):
    """Runs `pma-host-sim pil --track TRACK --firmware elf PIL_ARGS` under
    QEMU's block log; returns the PiL's standard output. Exits with its
    standard error if the PiL run fails."""
    tmp = tempfile.mkdtemp(prefix=f"pma-{who}-")
    fifo = os.path.join(tmp, "qemu.log")
    os.mkfifo(fifo)
    wrapper = os.path.join(tmp, "qemu.sh")
    with open(wrapper, "w") as f:
        f.write(f'#!/bin/sh\nexec qemu-system-arm "$@" -d in_asm,exec,nochain -D {fifo}\n')
    os.chmod(wrapper, 0o755)
    reader = threading.Thread(target=_read_log, args=(fifo, on_exec, blocks))
    reader.start()
    cmd = [HOST, "pil", "--track", TRACK, "--firmware", elf, "--qemu", wrapper,
           "--json", os.path.join(tmp, "pil.json")] + pil_args
    pil = subprocess.run(cmd, capture_output=True, text=True)
    reader.join()
    if pil.returncode != 0:
        sys.exit(f"{who}: the PiL run failed:\n{pil.stderr}")
    return pil.stdout


def symbolize(elf, addrs, who):
    """Inlining chain of each address: {address: (function names, source
    files)}, innermost first."""
    out = subprocess.run(
        ["llvm-symbolizer", f"--obj={elf}", "--inlining=true", "--functions=short"],
        input="\n".join(hex(a) for a in addrs),
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    chains = out.strip("\n").split("\n\n")
    if len(chains) != len(addrs):
        sys.exit(f"{who}: llvm-symbolizer returned an unexpected listing")
    res = {}
    for a, c in zip(addrs, chains):
        ls = c.split("\n")
        res[a] = (ls[0::2], ls[1::2])
    return res
