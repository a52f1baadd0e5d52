"""Type stubs of the Rust extension ``pma._native`` (PyO3); see ``pma`` for the public API.

Every function returns JSON text (parsed by ``pma``) or raw column data; an
error is a ``ValueError`` with the command line's one-line message.
"""

__version__: str

def run(
    strategy: str,
    track: str,
    vehicle: str,
    start_stop: str | None,
    dt: float,
    soc0: float | None,
    config_path: str | None,
    config_json: str | None,
    faults: list[str],
) -> tuple[str, list[tuple[str, str, bytes | list[str]]]]:
    """One run: the summary JSON and the series columns ``(name, dtype, data)``
    (``<f8``/``<i8``: little-endian bytes; ``str``: a list of names). GIL released."""

def case_study(
    track: str, vehicle: str, conventional_vehicle: str, dt: float, soc0: float | None
) -> str:
    """``case-study --json`` text. GIL released."""

def compare(track: str, vehicle: str, start_stop: str, dt: float, soc0: float | None) -> str:
    """``compare --json`` text. GIL released."""

def tracks() -> list[str]:
    """Embedded track names."""

def vehicles() -> list[str]:
    """Embedded vehicle names."""

def params(vehicle: str, start_stop: str) -> str:
    """Calibrated controller parameters as JSON."""

def load_track(track: str) -> str:
    """A validated track as JSON."""

def load_vehicle(vehicle: str) -> str:
    """A validated vehicle as JSON."""

def sweep_tasks(base_json: str, axes_json: str) -> list[str]:
    """The sweep's tasks (JSON), in point order; checks grid and base first."""

def run_task(task_json: str) -> str:
    """One task to its flat record (JSON); a failed run is a record with its error. GIL released."""

def sweep(base_json: str, axes_json: str, threads: int, progress: bool) -> str:
    """A sweep in this process (rayon; 0 threads: one per core); flat records as a JSON list. GIL released."""

def grid_file_help() -> str:
    """The grid file format of ``pma-host-sim sweep``."""

def fit_battery(log: str, battery: int, vehicle: str) -> tuple[str, str]:
    """``fit-battery --json`` text and the fitted ``[[batteries]]`` TOML. GIL released."""
