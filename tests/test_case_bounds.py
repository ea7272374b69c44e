"""Absurd values, deep YAML and a generated corpus of malformed case files (issue 16).

Every file either validates or gives only one-line ``FILE:LINE: field: message`` errors with
exit 2; no traceback, no hang, nothing allocated in proportion to an absurd number.
"""
from __future__ import annotations

import io
import random
import re
import resource
import time
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import pytest

from harness import cli
from harness.case_bounds import MAX_FRAMES, MAX_TOTAL_STEPS, derived_problems, machine_memory_bytes
from harness.caseio import CaseError, parse_case
from harness.run_plan import make_plan

ROOT = Path(__file__).resolve().parent.parent
CASES = sorted((ROOT / "cases").glob("*.yaml"))
CI_SMALL = (ROOT / "cases" / "ci_small.yaml").read_text()
LINE = re.compile(r"^(?P<file>[^:]+):(?P<line>\d+): (?P<path>\S+): (?P<msg>.+)$")


def _validate(*paths: Path) -> tuple[int, str, str]:
    """``harness validate`` in-process: (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        rc = cli.main(["validate", *map(str, paths)])
    return rc, out.getvalue(), err.getvalue()


def _one_problem(text: str) -> str:
    with pytest.raises(CaseError) as info:
        parse_case(text, "x.yaml")
    lines = [str(p) for p in info.value.problems]
    assert len(lines) == 1 and "\n" not in lines[0], lines
    assert LINE.match(lines[0]), lines[0]
    return lines[0]


@pytest.mark.parametrize("old, new, where, says", [
    ("strain: 2.0", "strain: 1.0e308", "26: protocol.shear.strain", "time steps in all"),
    ("frame_strain: 0.005", "frame_strain: 1.0e308", "32: numerics.output.frame_strain", "more than the whole run"),
    ("frame_strain: 0.005", "frame_strain: 1.0e-300", "32: numerics.output.frame_strain",
     "less than the shear strain of one time step"),
    ("density: 1.0", "density: 1.0e308", "13: material", "dt = inf"),
    ("pressure: 10.0", "pressure: 1.0e308", "25: protocol.shear.inertial_number", "shear strain per time step"),
    ("strain: 2.0", "strain: 1.0e5", "26: protocol.shear.strain", "8.74e+09 time steps"),
    ("strain_rate_max: 0.02", "strain_rate_max: 1.0e308", "27: protocol.shear.strain_rate_max",
     "per time step"),
    ("d_min: 1.0", "d_min: 1.0e-300", "13: material", "dt = 0"),
])
def test_absurd_values_are_one_line_errors_at_validate_time(old, new, where, says):
    assert old in CI_SMALL
    t0 = time.perf_counter()
    line = _one_problem(CI_SMALL.replace(old, new, 1))
    assert time.perf_counter() - t0 < 1.0
    assert line.startswith(f"x.yaml:{where}: ") and says in line, line


def test_memory_estimate_against_the_machine():
    text = CI_SMALL.replace("n_particles: 300", "n_particles: 10000000")
    line = _one_problem(text)
    assert "packing.n_particles: 10000000 discs and 402 frames need about" in line
    assert "this machine has" in line and "use fewer discs or fewer frames" in line
    loaded = parse_case(CI_SMALL, "x.yaml")
    assert derived_problems(loaded.case, memory_bytes=10 * 2**20)  # 10 MiB: even 300 discs fail
    assert machine_memory_bytes() and machine_memory_bytes() > 2**28


def test_frame_count_is_bounded_and_the_schedule_is_not_a_list():
    """A case just inside the step bound with a frame every 2 steps: refused for its frames; the
    lazy schedule of a huge (hand-made) plan costs nothing."""
    loaded = parse_case(CI_SMALL, "x.yaml")
    plan = make_plan(loaded.case, loaded.hash)
    import dataclasses

    huge = dataclasses.replace(plan, phases=tuple(dataclasses.replace(p, steps=10**12, frame_every=1)
                                                  for p in plan.phases))
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    sched = huge.frame_steps()
    assert len(sched) == 10**12 + 1 and sched[-1] == (10**12, 10**12, "shear")
    assert next(iter(sched[5 * 10**11:])) == (5 * 10**11, 5 * 10**11, "shear")
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before < 10_000  # kB
    line = _one_problem(CI_SMALL.replace("frame_strain: 0.005", "frame_strain: 1.0e-5")
                        .replace("strain: 2.0", "strain: 20.0"))
    assert "numerics.output.frame_strain: gives" in line and f"at most {MAX_FRAMES:.0e}" in line
    assert MAX_TOTAL_STEPS >= 10**8  # the shipped paper cases need 6e6 steps


def test_shipped_cases_are_inside_the_bounds():
    for path in CASES:
        loaded = parse_case(path.read_text(), str(path))
        assert derived_problems(loaded.case) == []


@pytest.mark.parametrize("depth", [21, 600, 20000])
def test_deep_yaml_is_one_line(depth, tmp_path):
    for text in ("a: " + "[" * depth + "]" * depth + "\n",
                 # block style (capped: 20000 indented levels are larger than the 1 MB limit)
                 "".join("  " * i + f"k{i}:\n" for i in range(min(depth, 900))) + "x: 1\n"):
        f = tmp_path / "deep.yaml"
        f.write_text(text)
        rc, out, err = _validate(f)
        lines = out.strip().splitlines()
        assert rc == 2 and len(lines) == 1 and "nested deeper than 20 levels" in lines[0], (out, err)
        assert LINE.match(lines[0]) and "Traceback" not in err


# --------------------------------------------------------------------------- generated corpus
_ABSURD = ["1.0e308", "-1", ".nan", "0", "-.inf", "1.0e-300", "true", "'text'", "[1, 2]", "{a: 1}",
           "~", "99999999999999999999999", "0x10", "1e5", "-0.0"]


def _mutations(text: str, rng: random.Random) -> list[tuple[str, str]]:
    """Malformed variants of one case text: (label, text)."""
    lines = text.splitlines(keepends=True)
    keyed = [i for i, ln in enumerate(lines) if re.match(r"^\s*[A-Za-z_]+:", ln)]
    scalar = [i for i in keyed if re.match(r"^\s*[A-Za-z_]+:\s*[^\s#{\[>|]", lines[i])]
    out: list[tuple[str, str]] = []
    for i in rng.sample(keyed, min(6, len(keyed))):               # deleted keys
        out.append((f"del{i}", "".join(lines[:i] + lines[i + 1:])))
    for i in rng.sample(scalar, min(8, len(scalar))):            # wrong types, absurd numbers
        head = lines[i].split(":", 1)[0]
        for k, v in enumerate(rng.sample(_ABSURD, 3)):
            out.append((f"val{i}_{k}", "".join(lines[:i] + [f"{head}: {v}\n"] + lines[i + 1:])))
    for i in rng.sample(keyed, min(2, len(keyed))):               # duplicated keys
        out.append((f"dup{i}", "".join(lines[:i + 1] + [lines[i]] + lines[i + 1:])))
    for cut in rng.sample(range(1, len(text)), min(4, len(text) - 1)):  # truncation
        out.append((f"cut{cut}", text[:cut]))
    raw = text.encode()
    for k in range(1):                                             # binary garbage
        pos = rng.randrange(len(raw))
        out.append((f"bin{k}", (raw[:pos] + bytes(rng.randrange(256) for _ in range(40)) + raw[pos:])
                    .decode("latin-1")))
    depth = rng.choice([25, 300, 3000])                            # deep nesting
    out.append(("deep", text + "extra: " + "{a: " * depth + "1" + "}" * depth + "\n"))
    out.append(("tab", text.replace("  ", "\t", 3)))
    return out


def test_malformed_corpus_gives_no_traceback(tmp_path):
    rng = random.Random(16)
    files = []
    for case in CASES:
        for label, text in _mutations(case.read_text(), rng):
            f = tmp_path / f"{case.stem}__{label}.yaml"
            f.write_bytes(text.encode("latin-1") if label.startswith("bin") else text.encode())
            files.append(f)
    assert len(files) >= 300
    t0 = time.perf_counter()
    n_ok = n_bad = 0
    slowest = 0.0
    for f in files:
        t1 = time.perf_counter()
        rc, out, err = _validate(f)
        slowest = max(slowest, time.perf_counter() - t1)
        assert "Traceback" not in out + err and rc in (0, 2), (f.name, rc, out, err)
        lines = [ln for ln in out.splitlines() if ln.strip()]
        if rc == 0:
            n_ok += 1
            assert len(lines) == 1 and lines[0].startswith("ok "), (f.name, out)
        else:
            n_bad += 1
            assert lines and err == "", (f.name, out, err)
            for ln in lines:
                m = LINE.match(ln)
                assert m and m["file"] == str(f), (f.name, ln)
    elapsed = time.perf_counter() - t0
    print(f"{len(files)} files: {n_ok} valid, {n_bad} refused in {elapsed:.1f} s "
          f"(slowest {slowest:.2f} s)")
    # about 6 s on an idle 2-core machine; the bounds leave room for a loaded one, and catch a hang
    assert n_bad > 0.8 * len(files) and slowest < 3.0 and elapsed < 60
