"""harness.ensemble_errors on a real seed sweep: each run's series read back from its trajectory
reproduces its summary's value, the pooled errors come out and reach the sweep page, and inputs
it cannot use give one line naming the file."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from harness.ensemble_errors import FRAME_MEANS, POOLED_FILE, ensemble_errors, main
from harness.sweep import run_sweep, write_sweep_report

ROOT = Path(__file__).resolve().parent.parent

SEEDS = """\
name: tinyseeds
base: {base}
engines: [reference]
axes:
  packing.n_particles: [120]
  protocol.shear.strain: [0.06]
  packing.seed: [1, 2, 3, 4]
observables: [solid_fraction, coordination, friction_coefficient]
"""


@pytest.fixture(scope="module")
def seed_sweep(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("seeds")
    p = tmp / "tinyseeds.yaml"
    p.write_text(SEEDS.format(base=ROOT / "cases" / "ci_small.yaml"))
    run_sweep(p, tmp / "out", workers=1, log=lambda *a: None)
    return tmp / "out" / "sweeps" / "tinyseeds"


def test_pooled_errors_of_a_seed_sweep(seed_sweep, capsys):
    result = ensemble_errors(seed_sweep)
    sweep = json.loads((seed_sweep / "sweep.json").read_text())
    rows = {r["observable"]: r for r in result["rows"]}
    assert set(rows) <= set(FRAME_MEANS) and "solid_fraction" in rows
    phi = rows["solid_fraction"]
    # the values read back are the summaries' values, seed by seed
    by_seed = {p["settings"]["packing.seed"]: p["observables"]["solid_fraction"]["value"]
               for p in sweep["points"]}
    assert phi["seeds"] == sorted(by_seed)
    assert phi["values"] == [by_seed[s] for s in phi["seeds"]]
    assert phi["sd_across_seeds"] == pytest.approx(float(np.std(phi["values"], ddof=1)))
    assert all(se > 0 for se in phi["pooled_stderr"]) and phi["pooled_tau_int_strain"] > 0
    assert main([str(seed_sweep), "--write"]) == 0
    assert "| `solid_fraction` | reference | 4 |" in capsys.readouterr().out
    saved = json.loads((seed_sweep / POOLED_FILE).read_text())
    assert saved["schema"] == "harness.pooled_errors/1" and saved["rows"] == json.loads(
        json.dumps(result["rows"]))
    page = write_sweep_report(seed_sweep, seed_sweep / "no-stability.json").read_text()
    assert "ratio, tau_int pooled over the points" in page


def test_inputs_it_cannot_use(seed_sweep, tmp_path, capsys):
    assert main([str(tmp_path)]) == 2
    assert f"{tmp_path / 'sweep.json'}: not found" in capsys.readouterr().err
    # points that differ by more than the seed
    other = tmp_path / "mixed"
    other.mkdir()
    data = json.loads((seed_sweep / "sweep.json").read_text())
    data["points"][0]["settings"]["protocol.shear.strain"] = 0.03
    (other / "sweep.json").write_text(json.dumps(data))
    assert main([str(other)]) == 2
    assert "differ by more than the seed" in capsys.readouterr().err
    # a run without its trajectory
    copy = tmp_path / "copy"
    shutil.copytree(seed_sweep, copy)
    case = data["points"][1]["case"]
    (copy / case / "reference" / "trajectory.h5").unlink()
    assert main([str(copy)]) == 2
    err = capsys.readouterr().err
    assert "trajectory.h5: no trajectory; rerun the sweep" in err and err.count("\n") == 1
