"""pma.sweep: in-process and on a dask LocalCluster, each point the run of its arguments."""

from __future__ import annotations

import pytest

import pma
from conftest import SHORT, without_wall

GRID = {"battery_capacity_ah": [60.0, 120.0], "soc_target": [0.5, 0.6]}
#: A coarse period keeps the suite quick; the bit-for-bit check of the
#: default journey is in test_run.py.
DT = 0.05


def summary_of(row: dict, grid_keys: set[str]) -> dict:
    skip = grid_keys | {"error", "wall_s"}
    out = {k: v for k, v in row.items() if k not in skip and not k.startswith("mode_share_")}
    out["mode_share"] = {k[len("mode_share_"):]: v for k, v in row.items() if k.startswith("mode_share_")}
    return out


def test_grid_points_in_order_with_values_and_summaries():
    df = pma.sweep(GRID, track=SHORT, dt=DT, progress=False)
    assert len(df) == 4 and df["error"].isna().all()
    assert df["battery_capacity_ah"].tolist() == [60.0, 60.0, 120.0, 120.0]
    assert df["soc_target"].tolist() == [0.5, 0.6, 0.5, 0.6]
    assert list(df.columns[:2]) == ["battery_capacity_ah", "soc_target"] and df.columns[-1] == "error"
    assert {"fc_cor_l", "soc_end", "mode_share_pure_electric", "strategy", "track"} <= set(df.columns)
    # Each point starts at its own SOC target and the soc_target point equals pma.run with it.
    assert df["soc_start"].round(6).tolist() == [0.5, 0.6, 0.5, 0.6]
    # The capacity reaches the run: 60 and 120 A·h differ.
    assert df["fc_cor_l"].iloc[0] != df["fc_cor_l"].iloc[2]
    # A point at the vehicle's own capacity is the pma.run of its other values.
    want = pma.run(track=SHORT, dt=DT, config={"soc_target": 0.6}).summary
    same = pma.sweep({"battery_capacity_ah": [90.0], "soc_target": [0.6]}, track=SHORT, dt=DT,
                     progress=False).to_dict("records")[0]
    assert summary_of(same, set(GRID)) == without_wall({k: v for k, v in want.items() if k != "soc_target"})


def test_dask_local_cluster_equals_points_run_one_by_one():
    distributed = pytest.importorskip("distributed")
    grid = {"soc_target": [0.5, 0.55, 0.6], "start_stop": ["off", "halt"]}
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        df = pma.sweep(grid, track=SHORT, dt=DT, client=client, progress=False)
    assert len(df) == 6 and df["error"].isna().all()
    for row in df.to_dict("records"):
        alone = pma.run(track=SHORT, dt=DT, start_stop=row["start_stop"],
                        config={"soc_target": row["soc_target"]}).summary
        assert summary_of(row, set(grid)) == without_wall(
            {k: v for k, v in alone.items() if k not in grid})
    # The cluster gives what the in-process sweep gives.
    local = pma.sweep(grid, track=SHORT, dt=DT, progress=False)
    assert df.drop(columns="wall_s").equals(local.drop(columns="wall_s"))


def test_a_failing_point_is_a_row_and_the_other_points_run():
    df = pma.sweep({"soc_target": [0.55, 1.5], "track": [SHORT, "/no/such/track.toml"]},
                   dt=DT, progress=False)
    assert len(df) == 4
    ok, bad = df[df["error"].isna()], df[df["error"].notna()]
    assert len(ok) == 1 and ok.iloc[0]["soc_target"] == 0.55 and ok.iloc[0]["fc_cor_l"] > 0
    assert len(bad) == 3
    assert "/no/such/track.toml" in bad.iloc[0]["error"]
    assert all("\n" not in e for e in bad["error"])


def test_without_pandas_rows_are_dicts(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "pandas", None)
    rows = pma.sweep({"soc_target": [0.55]}, track=SHORT, dt=DT, progress=False)
    assert isinstance(rows, list) and rows[0]["soc_target"] == 0.55 and rows[0]["error"] is None


def test_cli_sweep_is_the_same_sweep(cli, tmp_path):
    grid = tmp_path / "grid.toml"
    grid.write_text(
        f'track = "{SHORT}"\ndt = {DT}\n[grid]\nbattery_capacity_ah = [60.0, 120.0]\nsoc_target = [0.5, 0.6]\n')
    out = cli.json("sweep", str(grid), tmp=tmp_path)
    assert out["points"] == 4 and out["failed"] == 0
    df = pma.sweep(GRID, track=SHORT, dt=DT, progress=False)
    for got, want in zip(df.to_dict("records"), out["rows"]):
        assert {k: v for k, v in got.items() if k not in ("wall_s", "error")} == {
            k: v for k, v in want.items() if k not in ("wall_s", "error")}
    cli("sweep", str(grid), "--csv", str(tmp_path / "s.csv"), "--threads", "1")
    header = (tmp_path / "s.csv").read_text().splitlines()[0].split(",")
    assert header[:2] == ["battery_capacity_ah", "soc_target"] and header[-1] == "error"
