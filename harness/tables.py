"""Flat tables of the result files, for users' own analysis: one CSV beside each JSON.

``sweep.csv`` beside ``sweep.json`` (one row per run: its setting and packing seed, cost, every
observable's value and standard error), ``per_seed.csv`` beside an ensemble's ``comparison.json`` (one row per seed,
engine and observable) and ``FILE.csv`` beside ``harness bench --json FILE`` (the bench rows).
The JSON files stay the contract; the CSVs are derived from them and carry nothing else.
Columns are in a fixed order and floats are written with 17 significant digits (round trip).
"""
from __future__ import annotations

from pathlib import Path
from typing import Union

import pandas as pd

from harness.atomic import write_text_atomic


def sweep_table(sweep: dict) -> pd.DataFrame:
    """One row per sweep run: case, engine, settings (one column per axis), cost, observables."""
    rows = []
    for p in sweep.get("points") or []:
        row = {"case": p.get("case"), "engine": p.get("engine"), "point": p.get("point"),
               "seed": p.get("seed")}
        row.update({f"setting:{k}": v for k, v in (p.get("settings") or {}).items()})
        for k in ("n_particles", "steps", "particle_steps", "ns_per_particle_step", "wall_time_s",
                  "cached", "engine_version", "error"):
            row[k] = p.get(k)
        for name, o in sorted((p.get("observables") or {}).items()):
            row[f"{name}"] = (o or {}).get("value")
            row[f"{name}:stderr"] = (o or {}).get("stderr")
        rows.append(row)
    return pd.DataFrame(rows)


def per_seed_table(comparison: dict) -> pd.DataFrame:
    """One row per seed, engine and observable of an ensemble comparison (``ensemble.per_seed``)."""
    rows = []
    for r in ((comparison.get("ensemble") or {}).get("per_seed") or []):
        for engine, obs in sorted((r.get("observables") or {}).items()):
            for name, o in sorted(obs.items()):
                if isinstance(o, dict) and "value" in o:
                    rows.append({"seed": r.get("seed"), "case": r.get("case"), "engine": engine,
                                 "observable": name, "value": o.get("value"),
                                 "stderr": o.get("stderr")})
    return pd.DataFrame(rows, columns=["seed", "case", "engine", "observable", "value", "stderr"])


def bench_table(bench: dict) -> pd.DataFrame:
    """The rows of a ``harness bench --json`` file, one per engine, size, flavour and threads."""
    return pd.DataFrame(list(bench.get("rows") or []))


def write_csv(path: Union[str, Path], table: pd.DataFrame) -> Path:
    """Write ``table`` atomically as CSV (no index column)."""
    path = Path(path)
    write_text_atomic(path, table.to_csv(index=False, float_format="%.17g", lineterminator="\n"))
    return path
