"""The CSV tables beside the JSON results carry the same numbers, bit for bit."""
from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from harness.tables import bench_table, per_seed_table, sweep_table, write_csv

ROOT = Path(__file__).resolve().parents[1]
SWEEPS = sorted((ROOT / "reports" / "sweeps").glob("*/sweep.json"))


@pytest.mark.parametrize("path", SWEEPS, ids=[p.parent.name for p in SWEEPS])
def test_sweep_csv_round_trips_every_value(path, tmp_path):
    sweep = json.loads(path.read_text())
    csv = write_csv(tmp_path / "sweep.csv", sweep_table(sweep))
    back = pd.read_csv(csv)
    assert len(back) == len(sweep["points"])
    for row, point in zip(back.to_dict("records"), sweep["points"]):
        assert row["case"] == point["case"] and row["engine"] == point["engine"]
        for axis, value in point.get("settings", {}).items():
            assert row[f"setting:{axis}"] == value
        for name, o in point.get("observables", {}).items():
            for key, col in (("value", name), ("stderr", f"{name}:stderr")):
                if o.get(key) is None:
                    assert pd.isna(row[col])
                else:
                    assert row[col] == o[key]          # 17 digits: the same double


def test_per_seed_csv_has_one_row_per_seed_engine_and_observable(tmp_path):
    comparison = {"ensemble": {"per_seed": [
        {"seed": s, "case": f"c-s{s}", "observables": {
            "reference": {"solid_fraction": {"value": 0.8 + s * 1e-3, "stderr": 1e-3},
                          "homogeneity": {"value": None, "stderr": None}},
            "yade": {"solid_fraction": {"value": 0.81, "stderr": None}}}} for s in (1, 2, 3)]}}
    back = pd.read_csv(write_csv(tmp_path / "per_seed.csv", per_seed_table(comparison)))
    assert len(back) == 9 and list(back.columns) == ["seed", "case", "engine", "observable",
                                                     "value", "stderr"]
    ref = back[(back.engine == "reference") & (back.observable == "solid_fraction")]
    assert list(ref.value) == [0.8 + s * 1e-3 for s in (1, 2, 3)]
    assert back[back.observable == "homogeneity"].value.isna().all()


def test_bench_csv_rows():
    rows = [{"engine": "reference", "n": 1000, "variant": "exact", "threads": 1,
             "ns_per_particle_step": 41.5}, {"engine": "reference", "n": 1000, "variant": "fast",
                                             "threads": 2, "ns_per_particle_step": 30.25}]
    t = bench_table({"rows": rows})
    assert t.to_dict("records") == rows
