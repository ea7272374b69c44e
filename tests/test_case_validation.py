"""Case files: every way a case can be wrong gives one `FILE:LINE: field.path: message` line."""
from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

from harness.caseio import CaseError, load_case, parse_case

ROOT = Path(__file__).resolve().parent.parent
CASES = sorted((ROOT / "cases").glob("*.yaml"))

GOOD = """\
name: t
tier: ci
engines: [reference]
packing:
  kind: generated
  n_particles: 300
  diameter: {d_min: 1.0, d_max: 3.0}
  seed: 1
material:
  density: 1.0
  young: 1.0e4
  poisson: 0.5
  friction_coefficient: 0.5
protocol:
  pressure: 10.0
  preparation:
    strain_rate_max: 0.05
  shear:
    inertial_number: 1.0e-2
    strain: 1.0
    strain_rate_max: 0.02
numerics:
  dt_factor: 0.1
  output:
    frame_strain: 0.01
"""


def problems(text: str) -> list[tuple[int, str, str]]:
    with pytest.raises(CaseError) as info:
        parse_case(text, "x.yaml")
    out = []
    for p in info.value.problems:
        assert str(p).startswith(f"x.yaml:{p.line}: {p.path}: ")
        assert "\n" not in str(p)
        out.append((p.line, p.path, p.message))
    return out


def replace_line(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


def line_of(text: str, needle: str) -> int:
    for i, line in enumerate(text.splitlines(), 1):
        if needle in line:
            return i
    raise AssertionError(needle)


def test_good_case_is_valid():
    loaded = parse_case(GOOD, "x.yaml")
    assert loaded.case.packing.n_particles == 300
    assert loaded.case.material.young == 1.0e4
    assert len(loaded.hash) == 64


def test_hash_ignores_comments_and_formatting():
    a = parse_case(GOOD, "a.yaml").hash
    b = parse_case("# a comment\n" + GOOD.replace("d_min: 1.0", "d_min: 1.00"), "b.yaml").hash
    c = parse_case(GOOD.replace("seed: 1", "seed: 2"), "c.yaml").hash
    assert a == b != c


def test_yaml12_float_without_dot():
    loaded = parse_case(GOOD.replace("young: 1.0e4", "young: 1e4"), "x.yaml")
    assert loaded.case.material.young == 1e4


def test_unknown_key():
    text = replace_line(GOOD, "  seed: 1\n", "  seed: 1\n  colour: red\n")
    [(line, path, msg)] = problems(text)
    assert (line, path) == (line_of(text, "colour"), "packing.colour")
    assert "unknown key 'colour'" in msg and "n_particles" in msg


def test_wrong_type():
    text = replace_line(GOOD, "n_particles: 300", "n_particles: many")
    [(line, path, msg)] = problems(text)
    assert (line, path) == (line_of(text, "n_particles"), "packing.n_particles")
    assert "integer" in msg and "'many'" in msg


def test_float_for_int_is_refused():
    text = replace_line(GOOD, "n_particles: 300", "n_particles: 300.5")
    [(line, path, _)] = problems(text)
    assert path == "packing.n_particles"


@pytest.mark.parametrize("field,old,new,bound", [
    ("material.density", "density: 1.0", "density: -1.0", "> 0"),
    ("material.young", "young: 1.0e4", "young: 0.0", "> 0"),
    ("protocol.pressure", "pressure: 10.0", "pressure: -10.0", "> 0"),
    ("protocol.shear.strain", "strain: 1.0", "strain: 0", "> 0"),
    ("numerics.dt_factor", "dt_factor: 0.1", "dt_factor: -0.1", "> 0"),
])
def test_nonpositive_physical_quantity(field, old, new, bound):
    text = replace_line(GOOD, old, new)
    [(line, path, msg)] = problems(text)
    assert path == field
    assert line == line_of(text, new)
    assert bound in msg and "found" in msg


def test_negative_friction():
    text = replace_line(GOOD, "friction_coefficient: 0.5", "friction_coefficient: -0.2")
    [(line, path, msg)] = problems(text)
    assert (line, path) == (line_of(text, "friction_coefficient"), "material.friction_coefficient")
    assert ">= 0" in msg and "-0.2" in msg


def test_nan_is_refused():
    text = replace_line(GOOD, "poisson: 0.5", "poisson: .nan")
    [(line, path, msg)] = problems(text)
    assert (line, path) == (line_of(text, "poisson"), "material.poisson")
    assert "finite" in msg


def test_too_few_particles_for_the_cell():
    text = replace_line(GOOD, "n_particles: 300", "n_particles: 8")
    [(line, path, msg)] = problems(text)
    assert (line, path) == (line_of(text, "n_particles"), "packing.n_particles")
    assert "N=8" in msg and "n_particles >=" in msg


def test_dt_factor_above_stability_bound():
    text = replace_line(GOOD, "dt_factor: 0.1", "dt_factor: 1.3")
    [(line, path, msg)] = problems(text)
    assert (line, path) == (line_of(text, "dt_factor"), "numerics.dt_factor")
    assert "< 1.1547" in msg and "1.3" in msg


def test_beyond_linear_bound_is_a_permission_not_an_identity():
    """numerics.beyond_linear_bound lets a step above the linear bound through (the refusal
    names it), and does not change the case's hash: a sweep that grants it keeps its runs."""
    text = replace_line(GOOD, "dt_factor: 0.1", "dt_factor: 1.7")
    [(_, _, msg)] = problems(text)
    assert "numerics.beyond_linear_bound: true" in msg
    allowed = parse_case(text.replace("  dt_factor: 1.7\n", "  dt_factor: 1.7\n  beyond_linear_bound: true\n"),
                         "x.yaml")
    assert allowed.case.numerics.beyond_linear_bound and allowed.case.numerics.dt_factor == 1.7
    plain = parse_case(GOOD, "x.yaml")
    granted = parse_case(GOOD.replace("  dt_factor: 0.1\n", "  dt_factor: 0.1\n  beyond_linear_bound: true\n"),
                         "x.yaml")
    assert granted.hash == plain.hash


def test_frictionless_bound_is_sqrt2():
    text = replace_line(GOOD, "dt_factor: 0.1", "dt_factor: 1.3")
    text = replace_line(text, "friction_coefficient: 0.5", "friction_coefficient: 0.0")
    parse_case(text, "x.yaml")
    text = replace_line(text, "dt_factor: 1.3", "dt_factor: 1.42")
    [(_, path, msg)] = problems(text)
    assert path == "numerics.dt_factor" and "< 1.4142" in msg


def test_both_friction_forms():
    text = replace_line(GOOD, "friction_coefficient: 0.5", "friction_coefficient: 0.5\n  friction_angle: 0.4")
    [(line, path, msg)] = problems(text)
    assert (line, path) == (line_of(text, "material:"), "material")
    assert "exactly one" in msg


def test_missing_field_points_at_parent():
    text = replace_line(GOOD, "  seed: 1\n", "")
    [(line, path, msg)] = problems(text)
    assert (line, path) == (line_of(text, "packing:"), "packing.seed")
    assert "missing" in msg


def test_bad_union_kind():
    text = replace_line(GOOD, "kind: generated", "kind: lattice")
    [(line, path, msg)] = problems(text)
    assert path == "packing" and "lattice" in msg


def test_list_index_in_path():
    text = GOOD + "checks:\n  paper:\n    - {observable: solid_fraction, band: 0.05, reason: finite N}\n" \
                  "    - {observable: solid_fraction, band: -1, reason: x}\n"
    [(line, path, msg)] = problems(text)
    assert (line, path) == (line_of(text, "band: -1"), "checks.paper[1].band")


def test_paper_check_needs_a_paper_value():
    text = GOOD + "checks:\n  paper:\n    - {observable: friction_coefficient, band: 0.1, reason: x}\n"
    [(line, path, msg)] = problems(text)
    assert path == "checks.paper[0].observable" and "no value" in msg


@pytest.mark.parametrize("text,what", [
    ("", "empty"), ("   \n# only a comment\n", "empty"), ("- a\n- b\n", "list"),
    ("42\n", "single value"),
])
def test_empty_or_not_a_mapping(text, what):
    [(line, path, msg)] = problems(text)
    assert path == "(file)" and what in msg


def test_not_yaml():
    text = GOOD.replace("  seed: 1\n", "  seed: [1\n")
    [(line, path, msg)] = problems(text)
    assert path == "(file)" and "not valid YAML" in msg
    assert line > line_of(text, "seed:") - 1


def test_duplicated_key():
    text = replace_line(GOOD, "  seed: 1\n", "  seed: 1\n  seed: 2\n")
    [(line, path, msg)] = problems(text)
    first = line_of(text, "seed: 1")
    assert (line, path) == (first + 1, "packing.seed")
    assert f"first at line {first}" in msg


def test_python_tag_is_refused():
    text = replace_line(GOOD, "description", "description") if "description" in GOOD else GOOD
    text = text.replace("name: t\n", "name: t\ndescription: !!python/object/apply:os.system ['echo pwned']\n")
    [(line, path, msg)] = problems(text)
    assert (line, path) == (2, "description")
    assert "!!python/object/apply:os.system" in msg and "not allowed" in msg


def test_custom_tag_is_refused():
    text = GOOD.replace("seed: 1", "seed: !int 1")
    [(line, path, msg)] = problems(text)
    assert path == "packing.seed" and "not allowed" in msg


def test_alias_bomb_is_refused_quickly():
    bomb = "a: &a [x, x, x, x, x, x, x, x, x]\n"
    for i in range(1, 12):
        bomb += f"{chr(97 + i)}: &{chr(97 + i)} [" + ", ".join(f"*{chr(96 + i)}" for _ in range(9)) + "]\n"
    t0 = time.perf_counter()
    [(line, path, msg)] = problems(bomb)
    assert time.perf_counter() - t0 < 1.0
    assert line == 1 and "aliases" in msg


def test_binary_file(tmp_path):
    p = tmp_path / "b.yaml"
    p.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe")
    with pytest.raises(CaseError) as info:
        load_case(p)
    [problem] = info.value.problems
    assert str(problem).startswith(f"{p}:1: (file): ")


def test_missing_file(tmp_path):
    with pytest.raises(CaseError) as info:
        load_case(tmp_path / "nope.yaml")
    assert "cannot read" in str(info.value)


def test_several_problems_each_on_its_own_line():
    text = replace_line(GOOD, "density: 1.0", "density: 0")
    text = replace_line(text, "seed: 1", "seed: -3")
    got = problems(text)
    assert [p for _, p, _ in got] == ["packing.seed", "material.density"]


@pytest.mark.parametrize("path", CASES, ids=[p.stem for p in CASES])
def test_shipped_cases_are_valid(path):
    loaded = load_case(path)
    assert loaded.case.name == path.stem, "a case file is named after its case"


def test_cli_validate_exit_codes(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(replace_line(GOOD, "poisson: 0.5", "poisson: 2.0"))
    good = tmp_path / "good.yaml"
    good.write_text(GOOD)
    run = subprocess.run([sys.executable, "-m", "harness", "validate", str(good), str(bad)],
                         capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 2
    lines = run.stdout.strip().splitlines()
    assert lines[0] == "ok t"
    assert lines[1] == f"{bad}:{line_of(GOOD, 'poisson')}: material.poisson: must be <= 1.0 (found 2.0)"
    assert "Traceback" not in run.stderr
    ok = subprocess.run([sys.executable, "-m", "harness", "validate", str(good)],
                        capture_output=True, text=True, cwd=ROOT)
    assert ok.returncode == 0 and ok.stdout.strip() == "ok t"


def test_cli_schema_is_json():
    import json
    run = subprocess.run([sys.executable, "-m", "harness", "schema"], capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 0
    schema = json.loads(run.stdout)
    assert schema["additionalProperties"] is False
    assert "young" in schema["$defs"]["Material"]["properties"]
