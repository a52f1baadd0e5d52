"""Bad input raises ValueError with the CLI's message; inputs and results pickle."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import pma
from conftest import SHORT


def test_missing_file_is_the_cli_message(cli):
    want = cli.error("run", "--strategy", "pma", "--track", "/no/such/line.toml")
    with pytest.raises(ValueError) as e:
        pma.run(track="/no/such/line.toml")
    assert str(e.value) == want and "/no/such/line.toml" in want
    want = cli.error("run", "--strategy", "pma", "--vehicle", "/no/such/train.toml")
    with pytest.raises(ValueError, match="no such file") as e:
        pma.run(vehicle="/no/such/train.toml")
    assert str(e.value) == want


def test_bad_toml_names_file_and_line(cli, tmp_path):
    track = tmp_path / "broken.toml"
    track.write_text('name = "x"\n[[stops]]\nname = "A"\nposition_m = 0.0\ndwell_s = \n')
    want = cli.error("run", "--strategy", "pma", "--track", str(track))
    with pytest.raises(ValueError) as e:
        pma.run(track=track)
    assert str(e.value) == want and "broken.toml" in want
    cfg = tmp_path / "params.toml"
    cfg.write_text("ts_s = 0.01\nsoc_min = \"low\"\n")
    want = cli.error("run", "--strategy", "pma", "--config", str(cfg))
    with pytest.raises(ValueError) as e:
        pma.run(config=cfg)
    assert str(e.value) == want and "soc_min" in want and "line 2" in want
    with pytest.raises(ValueError, match="not a controller parameter"):
        pma.run(config={"soc_traget": 0.5})
    with pytest.raises(ValueError, match="`soc_max`.*expected a float"):
        pma.run(config={"soc_max": "high"})
    with pytest.raises(ValueError, match="broken.toml"):
        pma.load_track(track)


def test_bad_arguments_are_the_cli_messages(cli):
    # The CLI rejects an unknown strategy while parsing (clap); both name it and the known ones.
    with pytest.raises(ValueError, match="unknown strategy `fuzzy` \\(known: conventional, pma") as e:
        pma.run(strategy="fuzzy")
    assert "'fuzzy'" in cli.error("run", "--strategy", "fuzzy") and "\n" not in str(e.value)
    with pytest.raises(ValueError) as e:
        pma.run(soc0=1.5)
    assert str(e.value) == cli.error("run", "--strategy", "pma", "--soc0", "1.5")
    with pytest.raises(ValueError, match="invalid value 'engine' for '--fault <SPEC>'"):
        pma.run(faults=["engine"])
    with pytest.raises(ValueError, match="off, halt or always"):
        pma.run(start_stop="sometimes")


def test_bad_grid_key_fails_before_running(cli, tmp_path):
    with pytest.raises(ValueError, match="grid key `soc_traget`: not a sweep key"):
        pma.sweep({"soc_traget": [0.5]}, track=SHORT)
    with pytest.raises(ValueError, match="grid key `soc_target`: no values"):
        pma.sweep({"soc_target": []}, track=SHORT)
    with pytest.raises(ValueError, match="grid key `battery_capacity_ah`.*expected a number"):
        pma.sweep({"battery_capacity_ah": ["big"]}, track=SHORT)
    grid = tmp_path / "grid.toml"
    grid.write_text("[grid]\nsoc_traget = [0.5]\n")
    msg = cli.error("sweep", str(grid))
    assert msg.startswith(f"{grid}: grid key `soc_traget`: not a sweep key")


def test_inputs_and_results_pickle():
    r = pma.run("rule", SHORT, dt=0.05)
    back = pickle.loads(pickle.dumps(r))
    assert back == r and back.summary == r.summary
    assert all(np.array_equal(back.series[k], v, equal_nan=v.dtype.kind == "f") for k, v in r.series.items())
    inputs = {"grid": {"soc_target": np.array([0.5, 0.6]), "battery_capacity_ah": [60, 90]},
              "config": {"soc_min": 0.3}, "faults": ("aux-step:2x",)}
    assert pickle.loads(pickle.dumps(inputs))["config"] == {"soc_min": 0.3}
    df = pma.sweep(inputs["grid"], track=SHORT, dt=0.05, config=inputs["config"], progress=False)
    assert pickle.loads(pickle.dumps(df)).equals(df)
    # The distributed sweep ships these: plain strings and a module-level function.
    tasks = pma._native.sweep_tasks('{"track": "%s", "dt": 0.05}' % SHORT, '[["soc_target", [0.55]]]')
    cloudpickle = pytest.importorskip("cloudpickle")
    f = cloudpickle.loads(cloudpickle.dumps(pma._run_task))
    assert '"error":null' in f(pickle.loads(pickle.dumps(tasks))[0])
