"""Are a single run's error bars right for the packing it ran? Two realizations per packing.

    .venv/bin/python benchmarks/bench_within_packing.py [--exact reports/sweeps/demo_ensemble]
        [--fast reports/sweeps/demo_fast]

The committed demo ensemble runs 16 packings on the reference engine and on YADE; the fast-flavour
sweep runs the same 16 packings again on the reference engine's fast flavour. On one packing the
three runs start from the same state and part after a few thousand steps (other rounding), so
their steady means are independent realizations of that packing's dynamics. For each observable
and each pair of runs on the same packing this prints sd(a - b) / sqrt(mean(se_a^2 + se_b^2)),
the scatter of the difference against what the two claimed errors allow (about 1 for honest
errors; 16 pairs resolve it to about +-0.2), and the mean difference in units of its standard
error (t: a systematic difference between the flavours or engines). Packing-to-packing
variance cancels in each difference, so a ratio above 1 here is error the single run does not
see, not the packing. A second table gives the correlation of the per-seed values of each pair
over the packings (0 when the packing does not set the value, 1 when it does alone).
"""
from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

OBSERVABLES = ("solid_fraction", "coordination", "coordination_nonrattler", "friction_coefficient",
               "flatness_short", "flatness_long", "spectral_exponent", "diffusion_exponent")


def runs(sweep_dir: Path, label_of) -> dict:
    """{(seed, label): observables} of a committed sweep.json."""
    data = json.loads((sweep_dir / "sweep.json").read_text())
    return {(p["settings"]["packing.seed"], label_of(p)): p["observables"]
            for p in data["points"] if "error" not in p}


def pair_stats(a: dict, b: dict, observable: str) -> dict:
    d, var = [], []
    for seed in sorted(set(a) & set(b)):
        x = a[seed].get(observable) or {}
        y = b[seed].get(observable) or {}
        if None in (x.get("value"), y.get("value"), x.get("stderr"), y.get("stderr")):
            continue
        d.append(x["value"] - y["value"])
        var.append(x["stderr"] ** 2 + y["stderr"] ** 2)
    if len(d) < 3:
        return {"n": len(d)}
    d = np.asarray(d)
    sd = float(np.std(d, ddof=1))
    rms = math.sqrt(float(np.mean(var)))
    return {"n": len(d), "ratio": sd / rms, "t": float(d.mean()) / (sd / math.sqrt(len(d)))}


def pair_correlation(a: dict, b: dict, observable: str) -> dict:
    """Pearson correlation of the per-seed values of two run sets over their common seeds."""
    xs, ys = [], []
    for seed in sorted(set(a) & set(b)):
        x = (a[seed].get(observable) or {}).get("value")
        y = (b[seed].get(observable) or {}).get("value")
        if x is not None and y is not None:
            xs.append(x)
            ys.append(y)
    if len(xs) < 3:
        return {"n": len(xs)}
    return {"n": len(xs), "r": float(np.corrcoef(xs, ys)[0, 1])}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--exact", default="reports/sweeps/demo_ensemble")
    ap.add_argument("--fast", default="reports/sweeps/demo_fast")
    args = ap.parse_args(argv)
    exact = runs(Path(args.exact), lambda p: p["engine"])
    fast = runs(Path(args.fast), lambda p: "fast")
    by = {}
    for (seed, label), obs in {**exact, **fast}.items():
        by.setdefault(label, {})[seed] = obs
    pairs = (("reference", "yade"), ("reference", "fast"), ("yade", "fast"))
    head = "| observable | " + " | ".join(f"{a} vs {b}: ratio (t)" for a, b in pairs) + " |"
    print(head)
    print("|---" * (len(pairs) + 1) + "|")
    for o in OBSERVABLES:
        cells = []
        for a, b in pairs:
            s = pair_stats(by.get(a, {}), by.get(b, {}), o)
            cells.append(f"{s['ratio']:.2f} ({s['t']:+.1f}), {s['n']} pairs" if "ratio" in s
                         else f"- ({s['n']} pairs)")
        print(f"| `{o}` | " + " | ".join(cells) + " |")
    print()
    print("| observable | " + " | ".join(f"{a} vs {b}: correlation" for a, b in pairs) + " |")
    print("|---" * (len(pairs) + 1) + "|")
    for o in OBSERVABLES:
        cells = []
        for a, b in pairs:
            c = pair_correlation(by.get(a, {}), by.get(b, {}), o)
            cells.append(f"{c['r']:+.2f}, {c['n']} packings" if "r" in c else f"- ({c['n']})")
        print(f"| `{o}` | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
