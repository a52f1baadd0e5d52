"""Power management of hybrid off-highway trains, from Python.

The closed loop of ``pma-host-sim`` (Schalk & Aschemann, Energies 2017): the
publication's PMA and its baselines on a train and a track, with the same
results as the command line's JSON.

>>> import pma
>>> r = pma.run(track="staudenbahn-oneway")            # doctest: +SKIP
>>> r.summary["fc_cor_l"], r.series["soc"][-1]          # doctest: +SKIP

* :func:`run` one run (``pma-host-sim run``), :class:`RunResult`;
* :func:`case_study` (``case-study --json``), :func:`compare` (``compare --json``);
* :func:`sweep` a Cartesian grid of runs, in-process over every core or on a
  ``dask.distributed`` cluster;
* :func:`tracks`, :func:`vehicles`, :func:`params`, :func:`load_track`,
  :func:`load_vehicle`; :func:`fit_battery` (``fit-battery``).

Units are SI and written in the names (``_s``, ``_m``, ``_w``, ``_j``; ``_l``
litres, ``_pct`` percent); SOC is a fraction 0..1. Bad input raises
``ValueError`` with the command line's one-line message. Runs release the GIL.
"""

from __future__ import annotations

import json
import os
import sys
from typing import Any, Iterable, Mapping, Sequence, Union

import numpy as np

from . import _native

__version__: str = _native.__version__

__all__ = [
    "DEFAULT_TRACK",
    "DEFAULT_VEHICLE",
    "DEFAULT_CONVENTIONAL_VEHICLE",
    "DEFAULT_DT_S",
    "RunResult",
    "run",
    "case_study",
    "compare",
    "sweep",
    "tracks",
    "vehicles",
    "params",
    "load_track",
    "load_vehicle",
    "fit_battery",
    "GRID_FILE_HELP",
]

#: Default track (the Staudenbahn round trip).
DEFAULT_TRACK = "staudenbahn"
#: Default vehicle (two hybrid power units with a battery each).
DEFAULT_VEHICLE = "vt642-hybrid"
#: Conventional reference vehicle of the case study.
DEFAULT_CONVENTIONAL_VEHICLE = "vt642-diesel"
#: Default controller period Ts, s.
DEFAULT_DT_S = 0.01
#: The grid file format of ``pma-host-sim sweep`` (the same keys as :func:`sweep`).
GRID_FILE_HELP: str = _native.grid_file_help()

PathLike = Union[str, "os.PathLike[str]"]


def _name_or_path(x: PathLike) -> str:
    return os.fspath(x)


def _plain(o: Any) -> Any:
    """JSON fallback for numpy scalars and arrays."""
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, os.PathLike):
        return os.fspath(o)
    raise TypeError(f"{o!r} ({type(o).__name__}) is not a number, string, boolean or list")


def _dumps(o: Any) -> str:
    try:
        return json.dumps(o, default=_plain)
    except (TypeError, ValueError) as e:
        raise ValueError(str(e)) from None


def _config_args(config: PathLike | Mapping[str, Any] | None) -> tuple[str | None, str | None]:
    if config is None:
        return None, None
    if isinstance(config, Mapping):
        return None, _dumps(dict(config))
    return os.fspath(config), None


class RunResult:
    """One closed-loop run.

    Attributes:
        summary: the run summary of DESIGN §7 as a dict, equal to the
            ``pma-host-sim run --json`` object of the same run (with the fault
            figures when faults were injected).
        series: the time series sampled every second, a dict of 1-D numpy
            arrays named and ordered as the columns of ``run --out``'s CSV
            (``time_s`` first; units in the names; ``charge_factor`` is NaN
            for strategies without one; ``mode`` and ``drive_event`` are
            string arrays, ``gear`` and ``engines_on`` ``int64``).
    """

    __slots__ = ("summary", "series")

    def __init__(self, summary: dict[str, Any], series: dict[str, np.ndarray]):
        self.summary = summary
        self.series = series

    def to_pandas(self) -> "Any":
        """The time series as a ``pandas.DataFrame`` (needs pandas)."""
        try:
            import pandas as pd
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("RunResult.to_pandas needs pandas: pip install 'pma[pandas]'") from e
        return pd.DataFrame(self.series)

    def __getstate__(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        return (self.summary, self.series)

    def __setstate__(self, state: tuple[dict[str, Any], dict[str, np.ndarray]]) -> None:
        self.summary, self.series = state

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, RunResult):
            return NotImplemented
        return self.summary == other.summary and self.series.keys() == other.series.keys() and all(
            np.array_equal(a, other.series[k], equal_nan=a.dtype.kind == "f")
            for k, a in self.series.items()
        )

    def __repr__(self) -> str:
        s = self.summary
        return (
            f"RunResult({s.get('strategy')!r} start/stop {s.get('start_stop')!r} on {s.get('track')!r} "
            f"with {s.get('vehicle')!r}: FC_Cor {s.get('fc_cor_l', float('nan')):.3f} L, "
            f"{len(self.series.get('time_s', ()))} samples)"
        )


def _series(columns: Sequence[tuple[str, str, Any]]) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for name, dtype, data in columns:
        if dtype == "str":
            out[name] = np.array(data, dtype=str)
        else:
            out[name] = np.frombuffer(data, dtype=dtype).copy()
    return out


def run(
    strategy: str = "pma",
    track: PathLike = DEFAULT_TRACK,
    vehicle: PathLike = DEFAULT_VEHICLE,
    start_stop: str | None = "off",
    dt: float = DEFAULT_DT_S,
    soc0: float | None = None,
    config: PathLike | Mapping[str, Any] | None = None,
    faults: Iterable[str] = (),
) -> RunResult:
    """One closed-loop run: ``pma-host-sim run`` with the same arguments.

    Args:
        strategy: ``conventional``, ``pma``, ``pma-route``, ``rule``, ``ecms``,
            ``aecms`` or ``dp``.
        track: an embedded track name (see :func:`tracks`) or a track TOML file.
        vehicle: an embedded vehicle name (see :func:`vehicles`) or a TOML file.
        start_stop: ``off``, ``halt`` or ``always`` (``--start-stop``); ``None``
            takes the config's ``start_stop``.
        dt: controller period Ts, s.
        soc0: initial SOC, fraction; ``None`` starts at the SOC target.
        config: controller parameters over the vehicle's calibration, as a
            TOML file (``--config``) or a dict of the same fields
            (:func:`params` lists them).
        faults: ``--fault`` specifications, e.g. ``"engine-fail:unit=1,at=600s"``.

    Returns:
        The :class:`RunResult`.

    Raises:
        ValueError: bad input (the command line's one-line message, naming
            the file, the entry and the rule), or a run that cannot finish.
    """
    path, table = _config_args(config)
    summary, columns = _native.run(
        strategy,
        _name_or_path(track),
        _name_or_path(vehicle),
        start_stop,
        float(dt),
        None if soc0 is None else float(soc0),
        path,
        table,
        [str(f) for f in faults],
    )
    return RunResult(json.loads(summary), _series(columns))


def case_study(
    track: PathLike = DEFAULT_TRACK,
    vehicle: PathLike = DEFAULT_VEHICLE,
    conventional_vehicle: PathLike = DEFAULT_CONVENTIONAL_VEHICLE,
    dt: float = DEFAULT_DT_S,
    soc0: float | None = None,
) -> dict[str, Any]:
    """The publication's case study: ``pma-host-sim case-study --json`` as a dict.

    Conventional, hybrid, start/stop at halt, start/stop also while cruising
    (``runs``, in this order) and the three reductions of Fig. 11b in points of
    the conventional FC_Cor.
    """
    return json.loads(
        _native.case_study(
            _name_or_path(track),
            _name_or_path(vehicle),
            _name_or_path(conventional_vehicle),
            float(dt),
            None if soc0 is None else float(soc0),
        )
    )


def compare(
    track: PathLike = DEFAULT_TRACK,
    vehicle: PathLike = DEFAULT_VEHICLE,
    start_stop: str = "off",
    dt: float = DEFAULT_DT_S,
    soc0: float | None = None,
) -> dict[str, Any]:
    """Every strategy on one track and train: ``pma-host-sim compare --json`` as a dict.

    Includes the DP optimum, so it takes the DP's time (about a minute on the
    default journey).
    """
    return json.loads(
        _native.compare(
            _name_or_path(track),
            _name_or_path(vehicle),
            start_stop,
            float(dt),
            None if soc0 is None else float(soc0),
        )
    )


def tracks() -> list[str]:
    """Names of the embedded tracks."""
    return list(_native.tracks())


def vehicles() -> list[str]:
    """Names of the embedded vehicles (train configurations)."""
    return list(_native.vehicles())


def params(vehicle: PathLike = DEFAULT_VEHICLE, start_stop: str = "off") -> dict[str, Any]:
    """The controller parameters calibrated for ``vehicle`` (``pma-host-sim params``) as a dict.

    Its keys are the names a ``config`` dict and a sweep grid take.
    """
    return json.loads(_native.params(_name_or_path(vehicle), start_stop))


def load_track(path: PathLike) -> dict[str, Any]:
    """Loads and validates a track (a TOML file or an embedded name); returns its data."""
    return json.loads(_native.load_track(_name_or_path(path)))


def load_vehicle(path: PathLike) -> dict[str, Any]:
    """Loads and validates a vehicle (a TOML file or an embedded name); returns its data."""
    return json.loads(_native.load_vehicle(_name_or_path(path)))


def fit_battery(
    log: PathLike, battery: int = 0, vehicle: PathLike = DEFAULT_VEHICLE
) -> dict[str, Any]:
    """Fits the charge and discharge R_i(SOC) tables of a battery to a log:
    ``pma-host-sim fit-battery --log LOG --battery N --vehicle V``.

    Args:
        log: a CSV with ``time_s`` and ``battery{N}_voltage_v``,
            ``battery{N}_current_a`` (+ discharging), ``battery{N}_soc`` (e.g.
            the ``run --out`` series).
        battery: the battery index N (of the log's columns and the vehicle's batteries).
        vehicle: the vehicle whose battery the fit starts from (name or TOML file).

    Returns:
        The ``--json`` object as a dict, plus ``"batteries_toml"``: the fitted
        battery as the ``[[batteries]]`` TOML section of ``--out``.
    """
    text, toml_section = _native.fit_battery(_name_or_path(log), int(battery), _name_or_path(vehicle))
    out = json.loads(text)
    out["batteries_toml"] = toml_section
    return out


def _run_task(task: str) -> str:
    """Worker side of a distributed sweep: one task (JSON) to one flat record (JSON)."""
    return _native.run_task(task)


def _frame(records: list[dict[str, Any]]) -> Any:
    try:
        import pandas as pd
    except ImportError:
        return records
    return pd.DataFrame.from_records(records, columns=_columns(records))


def _columns(records: list[dict[str, Any]]) -> list[str]:
    cols: list[str] = []
    seen: set[str] = set()
    for r in records:
        for k in r:
            if k != "error" and k not in seen:
                seen.add(k)
                cols.append(k)
    return cols + ["error"]


def sweep(
    grid: Mapping[str, Any],
    *,
    track: PathLike = DEFAULT_TRACK,
    vehicle: PathLike = DEFAULT_VEHICLE,
    strategy: str = "pma",
    start_stop: str | None = None,
    dt: float = DEFAULT_DT_S,
    soc0: float | None = None,
    config: PathLike | Mapping[str, Any] | None = None,
    faults: Iterable[str] = (),
    client: Any = None,
    progress: bool = True,
    threads: int | None = None,
) -> Any:
    """One run per point of the Cartesian product of ``grid``.

    Args:
        grid: ``{key: [values]}``; the first key varies slowest, a value that
            is not a list is a one-point axis. Keys: ``strategy``,
            ``start_stop``, ``track``, ``vehicle``, ``dt``, ``soc0``,
            ``battery_capacity_ah`` (every battery, A·h: cells of that much
            capacity and inversely scaled resistance), ``mg_rated_power_w``
            (every MG, W: re-rated, same maps), and any controller parameter by
            its :func:`params` name (e.g. ``soc_target``). The vehicle
            quantities go through the vehicle's calibration, so the plant and
            the controller see them alike.
        track, vehicle, strategy, start_stop, dt, soc0, config, faults: the
            base of every point (as in :func:`run`); a grid key replaces it.
            ``start_stop=None`` takes the parameters' (off unless the config
            sets it); ``soc0=None`` starts each point at its SOC target.
        client: ``None`` runs in this process on every core (rayon, GIL
            released); a ``dask.distributed.Client`` runs one task per point
            on its cluster (``LocalCluster``, dask-jobqueue, ...). Track,
            vehicle and config files must then be readable on the workers.
        progress: a progress bar on stderr (in-process: in a terminal only).
        threads: worker threads in-process (``None``: one per core).

    Returns:
        A ``pandas.DataFrame`` (a list of dicts without pandas), one row per
        point in point order: the grid values, the run summary's fields (those
        not named like a grid key; ``mode_share`` spread into
        ``mode_share_<mode>``) and ``error`` (``None``, or the one-line error
        of a point that failed: the other points still run).

    Raises:
        ValueError: a bad grid key or value, or a bad base, before anything runs.
    """
    base = {
        "track": _name_or_path(track),
        "vehicle": _name_or_path(vehicle),
        "strategy": strategy,
        "start_stop": start_stop,
        "dt": float(dt),
        "soc0": None if soc0 is None else float(soc0),
        "faults": [str(f) for f in faults],
    }
    if config is not None:
        base["config"] = os.fspath(config) if not isinstance(config, Mapping) else dict(config)
    axes = [
        (str(k), list(v) if isinstance(v, (list, tuple, np.ndarray, range)) else v)
        for k, v in grid.items()
    ]
    base_json, axes_json = _dumps(base), _dumps(axes)
    if client is None:
        records = json.loads(_native.sweep(base_json, axes_json, int(threads or 0), bool(progress)))
        return _frame(records)
    tasks = _native.sweep_tasks(base_json, axes_json)
    futures = client.map(_run_task, tasks, pure=False)
    if progress:
        from distributed import as_completed

        for done, _ in enumerate(as_completed(futures), start=1):
            print(f"\rsweep: {done}/{len(futures)} points", end="", file=sys.stderr, flush=True)
        print(file=sys.stderr)
    results = client.gather(futures)
    return _frame([json.loads(r) for r in results])
