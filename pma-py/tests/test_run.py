"""pma.run against the command line: the same run, the same numbers."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

import pma
from conftest import SHORT, without_wall


def test_default_journey_equals_the_cli_json_bit_for_bit(cli, tmp_path):
    want = cli.json("run", "--strategy", "pma", tmp=tmp_path)
    got = pma.run()
    assert list(got.summary) == list(want), "same fields in the same order"
    assert without_wall(got.summary) == without_wall(want)
    for k, v in without_wall(want).items():
        if isinstance(v, float):
            assert got.summary[k].hex() == v.hex(), k  # bit for bit, not approximately


def test_options_reach_the_run_as_on_the_cli(cli, tmp_path):
    cfg = tmp_path / "p.toml"
    cfg.write_text("soc_target = 0.6\ncharge_factor_min = 0.8\n")
    args = ["run", "--strategy", "pma", "--track", SHORT, "--start-stop", "halt", "--dt", "0.02",
            "--soc0", "0.5", "--config", str(cfg)]
    want = cli.json(*args, tmp=tmp_path)
    got = pma.run("pma", SHORT, start_stop="halt", dt=0.02, soc0=0.5, config=cfg)
    assert without_wall(got.summary) == without_wall(want)
    # The same fields as a dict are the same config.
    as_dict = pma.run("pma", SHORT, start_stop="halt", dt=0.02, soc0=0.5,
                      config={"soc_target": 0.6, "charge_factor_min": 0.8})
    assert without_wall(as_dict.summary) == without_wall(want)
    assert want["soc_target"] == pytest.approx(0.6)


def test_faults_give_the_cli_fault_summary(cli, tmp_path):
    spec = "aux-step:2x,at=300s"
    want = cli.json("run", "--strategy", "pma", "--track", SHORT, "--fault", spec, tmp=tmp_path)
    got = pma.run(track=SHORT, faults=[spec])
    assert without_wall(got.summary) == without_wall(want)
    assert got.summary["faults"] == [spec] and got.summary["fault_start_s"][0] is not None


def test_series_are_the_csv_columns_with_their_units(cli, tmp_path):
    cli("run", "--strategy", "rule", "--track", SHORT, "--out", str(tmp_path))
    with open(tmp_path / "rule.csv", newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    r = pma.run("rule", SHORT)
    s, series = r.summary, r.series
    assert list(series) == header and header[0] == "time_s"
    n = len(body)
    assert all(a.ndim == 1 and len(a) == n for a in series.values())
    for j, name in enumerate(header):
        a = series[name]
        if a.dtype.kind == "f":
            col = np.array([float(row[j]) if row[j] else math.nan for row in body])
            assert np.array_equal(a, col, equal_nan=True), name
        elif a.dtype.kind == "i":
            assert a.tolist() == [int(row[j]) for row in body], name
        else:
            assert a.tolist() == [row[j] for row in body], name
    # Units: seconds every 1 s sample, metres to the journey's end, m/s, fractions, litres.
    t = series["time_s"]
    assert np.all(np.diff(t) > 0) and np.allclose(np.diff(t), 1.0, atol=1e-6)
    assert s["duration_s"] - 1.0 <= t[-1] <= s["duration_s"] + 1e-9
    assert abs(series["position_m"][-1] - s["distance_m"]) < 1.0
    assert series["speed_mps"].max() <= series["speed_limit_mps"].max() + 1e-9 < 120 / 3.6
    assert np.all((series["soc"] >= s["soc_min"] - 1e-12) & (series["soc"] <= s["soc_max"] + 1e-12))
    assert 0.0 < series["fuel_l"][-1] <= s["fuel_l"] and np.all(np.diff(series["fuel_l"]) >= 0)
    assert np.isnan(series["charge_factor"]).all()  # rule has no charge factor
    assert set(series["mode"]) <= set(s["mode_share"])  # every mode name (Table 3)
    df = r.to_pandas()
    assert list(df.columns) == header and len(df) == n


def test_case_study_is_the_cli_json(cli, tmp_path):
    want = cli.json("case-study", "--track", SHORT, tmp=tmp_path)
    got = pma.case_study(track=SHORT)
    assert [without_wall(x) for x in got["runs"]] == [without_wall(x) for x in want["runs"]]
    assert {k: v for k, v in got.items() if k != "runs"} == {k: v for k, v in want.items() if k != "runs"}


def test_lists_params_and_loaders(cli, tmp_path):
    assert pma.tracks() == [line.split()[0] for line in cli("tracks").stdout.splitlines()]
    assert pma.vehicles() == cli("vehicles").stdout.split()
    p = pma.params("vt642-hybrid")
    assert p["soc_target"] == pytest.approx(0.55) and p["units"] == 2
    track_file = tmp_path / "t.toml"
    track_file.write_text(cli("tracks", "--export", SHORT).stdout)
    assert pma.load_track(track_file) == pma.load_track(SHORT)
    veh_file = tmp_path / "v.toml"
    veh_file.write_text(cli("vehicles", "--export", "vt642-hybrid").stdout)
    v = pma.load_vehicle(veh_file)
    assert v == pma.load_vehicle("vt642-hybrid") and len(v["units"]) == 2


def test_fit_battery_is_the_cli_fit(cli, tmp_path):
    cli("run", "--strategy", "pma", "--track", SHORT, "--out", str(tmp_path))
    log = tmp_path / "pma-off.csv"
    want = cli.json("fit-battery", "--log", str(log), tmp=tmp_path)
    got = pma.fit_battery(log)
    toml_section = got.pop("batteries_toml")
    assert got == want and "[[batteries]]" in toml_section
    with pytest.raises(ValueError, match="--battery 5"):
        pma.fit_battery(log, battery=5)
