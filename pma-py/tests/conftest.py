"""Shared fixtures: the command-line binary the package is compared with."""

from __future__ import annotations

import json
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
#: The short line most tests run on (one way, 27 km, ~0.5 s a run).
SHORT = "staudenbahn-oneway"


def cli_path() -> pathlib.Path:
    p = pathlib.Path(os.environ.get("PMA_HOST_SIM", ROOT / "target" / "release" / "pma-host-sim"))
    if not p.is_file():
        pytest.fail(
            f"{p} is missing: build it with `cargo build --release -p pma-host-sim` "
            "(`cargo xtask py` does) or set PMA_HOST_SIM"
        )
    return p


class Cli:
    """Runs ``pma-host-sim``."""

    def __init__(self, path: pathlib.Path):
        self.path = path

    def __call__(self, *args: str, check: bool = True) -> subprocess.CompletedProcess:
        p = subprocess.run([str(self.path), *args], capture_output=True, text=True)
        if check and p.returncode != 0:
            raise AssertionError(f"pma-host-sim {' '.join(args)} failed: {p.stderr}")
        return p

    def json(self, *args: str, tmp: pathlib.Path) -> dict:
        out = tmp / "cli.json"
        self(*args, "--json", str(out))
        return json.loads(out.read_text())

    def error(self, *args: str) -> str:
        """The one-line error of a failing command, without ``error: ``."""
        p = self(*args, check=False)
        assert p.returncode != 0, f"pma-host-sim {' '.join(args)} succeeded"
        lines = [line for line in p.stderr.splitlines() if line.strip()]
        assert len(lines) == 1 and lines[0].startswith("error: "), p.stderr
        return lines[0][len("error: ") :]


@pytest.fixture(scope="session")
def cli() -> Cli:
    return Cli(cli_path())


def without_wall(summary: dict) -> dict:
    """A summary without its one non-deterministic field."""
    return {k: v for k, v in summary.items() if k != "wall_s"}
