"""The typed result files (harness.models): every committed file validates, a fresh run's files
round-trip through the models, bad files give one-line errors naming the file and the field,
the bench table shapes are normalised in one place, and ``harness schema KIND`` prints them."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from harness.models import (BENCH_SCHEMA, COMPARISON_SCHEMA, MODELS, SUMMARY_SCHEMA, SWEEP_SCHEMA,
                            Bench, Check, CheckStatus, Comparison, ResultFileError, Summary,
                            checked, load_result, validate_result)

ROOT = Path(__file__).resolve().parent.parent
REPORTS = ROOT / "reports"
KIND_OF = {"summary.json": "summary", "comparison.json": "comparison", "sweep.json": "sweep"}


def _committed() -> list[tuple[Path, str]]:
    files = [(p, KIND_OF[p.name]) for name in KIND_OF for p in REPORTS.rglob(name)]
    files += [(p, "bench") for p in REPORTS.rglob("*bench*.json")]
    return sorted(files)


COMMITTED = _committed()


def test_the_committed_results_are_there():
    kinds = [k for _, k in COMMITTED]
    # reports/paper: 2 comparisons and 3 summaries; reports/sweeps: one sweep.json per sweep
    assert kinds.count("comparison") >= 2 and kinds.count("summary") >= 3 and kinds.count("sweep") >= 7


@pytest.mark.parametrize("path,kind", COMMITTED, ids=[str(p.relative_to(ROOT)) for p, _ in COMMITTED])
def test_every_committed_result_file_validates(path, kind):
    data = load_result(path, kind)
    raw = json.loads(path.read_text())
    # a file is read as it is (a version-1 comparison gets the version-2 schema string only):
    # the model changes no number
    assert {k: v for k, v in data.items() if k != "schema"} == \
        {k: v for k, v in raw.items() if k != "schema"}
    assert data["schema"] == MODELS[kind].SCHEMA
    model = load_result(path, kind, model=True)
    assert isinstance(model, MODELS[kind]) and model.schema_ == MODELS[kind].SCHEMA


# ------------------------------------------------------------------------------ round trips
@pytest.fixture(scope="module")
def analytic_run(tmp_path_factory):
    """A real reference run of an analytic case (seconds): its summary.json and comparison.json."""
    from harness.caseio import load_case
    from harness.compare import compare_case

    out = tmp_path_factory.mktemp("models")
    result = compare_case(load_case(ROOT / "cases" / "analytic_normal_impact.yaml"), out,
                          engines=["reference"], log=lambda *a: None)
    case_dir = out / "analytic_normal_impact"
    return result, case_dir


@pytest.mark.parametrize("kind,rel", [("summary", "reference/summary.json"),
                                      ("comparison", "comparison.json")])
def test_written_files_round_trip(analytic_run, kind, rel):
    result, case_dir = analytic_run
    path = case_dir / rel
    raw = json.loads(path.read_text())
    assert raw["schema"] == MODELS[kind].SCHEMA
    model = load_result(path, kind, model=True)
    # model -> JSON -> model: the same data, the same keys (no default added, none dropped)
    dumped = model.model_dump(mode="json", by_alias=True, exclude_unset=True)
    assert dumped == raw
    assert type(model).model_validate_json(json.dumps(dumped)) == model
    if kind == "comparison":
        assert raw == json.loads(json.dumps(result))          # what compare_case returned
        assert all(isinstance(c, Check) and c.status is CheckStatus.PASS for c in model.checks)


def test_writers_and_models_name_the_same_schemas():
    from harness import compare, summary

    assert summary.SCHEMA == SUMMARY_SCHEMA and compare.SCHEMA == COMPARISON_SCHEMA
    assert (SWEEP_SCHEMA, BENCH_SCHEMA) == ("harness.sweep/2", "harness.bench/1")


# ---------------------------------------------------------------------------------- errors
def _comparison(**change) -> dict:
    d = json.loads((REPORTS / "paper" / "paper_4000" / "comparison.json").read_text())
    d.update(change)
    return d


def _one_line(exc: ResultFileError) -> str:
    msg = str(exc)
    assert "\n" not in msg
    return msg


def test_wrong_schema_string_gives_one_line(tmp_path):
    p = tmp_path / "comparison.json"
    p.write_text(json.dumps(_comparison(schema="harness.comparison/9")))
    with pytest.raises(ResultFileError) as info:
        load_result(p, "comparison")
    msg = _one_line(info.value)
    assert msg.startswith(f"{p}: comparison file, schema 'harness.comparison/9': schema: ")
    assert "unknown schema (this harness reads harness.comparison/2, harness.comparison/1)" in msg
    assert "fix: rerun `harness compare paper_4000`" in msg
    # a summary given where a comparison is expected is an unknown schema too
    s = tmp_path / "summary.json"
    s.write_text((REPORTS / "paper" / "paper_4000" / "reference" / "summary.json").read_text())
    with pytest.raises(ResultFileError, match="schema 'harness.summary/1': schema: unknown"):
        load_result(s, "comparison")


def test_missing_required_field_names_file_and_field(tmp_path):
    d = _comparison()
    del d["checks"][0]["status"]
    p = tmp_path / "comparison.json"
    p.write_text(json.dumps(d))
    with pytest.raises(ResultFileError) as info:
        load_result(p, "comparison")
    msg = _one_line(info.value)
    assert msg.startswith(f"{p}: comparison file, schema 'harness.comparison/2': checks[0].status: "
                          "Field required")
    assert info.value.field == "checks[0].status" and "fix: rerun `harness compare" in msg
    s = json.loads((REPORTS / "paper" / "paper_4000" / "reference" / "summary.json").read_text())
    del s["engine_version"]
    (tmp_path / "summary.json").write_text(json.dumps(s))
    with pytest.raises(ResultFileError, match=r"summary.json: summary file, schema "
                                              r"'harness.summary/1': engine_version: Field required; "
                                              r"fix: rerun `harness compare paper_4000 --rerun`"):
        load_result(tmp_path / "summary.json", "summary")


def test_bad_values_and_inconsistent_verdicts_are_refused():
    for change, field, text in [
        ({"n_checks": "7"}, "n_checks", "valid integer"),
        ({"n_failed": 5}, "n_failed", "is 5 but the checks give"),
        ({"passed": True}, "passed", "is True but the checks give False"),
        ({"extra_key": 1}, "extra_key", "Extra inputs are not permitted"),
    ]:
        with pytest.raises(ResultFileError) as info:
            validate_result(_comparison(**change), "comparison", "c.json")
        assert info.value.field == field and text in str(info.value), str(info.value)
    d = _comparison()
    d["checks"][0]["status"] = "passed"
    with pytest.raises(ResultFileError, match=r"checks\[0\]\.status: Input should be 'pass', 'fail' "
                                              r"or 'not computed'"):
        validate_result(d, "comparison", "c.json")
    d = _comparison()
    d["checks"][0]["passed"] = not d["checks"][0]["passed"]
    with pytest.raises(ResultFileError, match=r"checks\[0\]\.status: status '\w+' disagrees"):
        validate_result(d, "comparison", "c.json")


def test_no_number_is_required_to_be_finite():
    """Writers turn NaN into null: every estimate may be null."""
    d = _comparison()
    d["checks"][0].update(value=None, stderr=None, expected_stderr=None, tolerance_value=None,
                          difference=None, passed=False, status="not computed")
    d.update(passed=False, n_failed=sum(c["status"] == "fail" for c in d["checks"]),
             n_not_computed=sum(c["status"] == "not computed" for c in d["checks"]))
    assert isinstance(validate_result(d, "comparison"), Comparison)


def test_a_writer_cannot_write_an_invalid_file(tmp_path):
    with pytest.raises(ResultFileError, match="a bug of the harness"):
        checked({"schema": SUMMARY_SCHEMA, "case": "x"}, "summary", tmp_path / "summary.json")
    with pytest.raises(ResultFileError, match="a writer must write harness.comparison/2"):
        checked({"schema": "harness.comparison/0"}, "comparison", tmp_path / "comparison.json")
    from harness.summary import write_summary

    with pytest.raises(ResultFileError, match="summary.json: summary file.*: case: Field required"):
        write_summary(tmp_path / "summary.json", {"schema": SUMMARY_SCHEMA})
    assert not (tmp_path / "summary.json").exists()


def test_report_shows_an_invalid_file_as_one_problem(tmp_path):
    from harness.report import read_case

    d = _comparison()
    del d["case_hash"]
    (tmp_path / "paper_4000").mkdir()
    (tmp_path / "paper_4000" / "comparison.json").write_text(json.dumps(d))
    cf = read_case(tmp_path, "paper_4000")
    assert cf.comparison is None
    (problem,) = cf.problems
    assert "comparison.json: comparison file" in problem and ": case_hash: Field required" in problem


def test_paper_results_refuse_an_invalid_committed_file(tmp_path):
    from harness.paper_results import agreement_table

    d = _comparison()
    d["checks"][0]["value"] = "0.81"
    p = tmp_path / "comparison.json"
    p.write_text(json.dumps(d))
    with pytest.raises(ResultFileError, match=r"checks\[0\]\.value: Input should be a valid number"):
        agreement_table(p)
    assert agreement_table(tmp_path / "absent.json") is None


# ----------------------------------------------------------------------------------- bench
def test_bench_table_shapes_migrate_to_one_model():
    shapes = [
        [{"case": "a", "engine": "reference", "ns_per_particle_step": 80.0}],
        {"note": "n", "rows": [{"a": 1}, {"a": 3, "c": "x"}]},
        {"columns": ["engine", "ns"], "rows": [["reference", 80.0], ["yade"]]},
    ]
    models = [validate_result(s, "bench") for s in shapes]
    assert all(isinstance(m, Bench) and m.schema_ == BENCH_SCHEMA for m in models)
    assert Bench.migrate(shapes[2])["rows"] == [{"engine": "reference", "ns": 80.0},
                                                 {"engine": "yade", "ns": None}]
    assert Bench.migrate({"rows": [[1, 2]]})["columns"] == ["column 1", "column 2"]
    with pytest.raises(ResultFileError, match=r"rows\[1\]: Input should be a valid dictionary"):
        validate_result({"rows": [{"a": 1}, [2]]}, "bench", "bench.json")
    with pytest.raises(ResultFileError, match=r"rows\[0\]\.n: Input should be a valid integer"):
        validate_result({"rows": [{"n": "many"}]}, "bench", "bench.json")


def test_bench_json_of_harness_bench_validates(tmp_path):
    from harness.bench import machine

    result = {"schema": BENCH_SCHEMA, "machine": machine(),
              "rows": [{"engine": "reference", "n": 1000, "variant": "exact", "threads": 1,
                        "mode": "servo", "frictional": True, "damping": 0.0, "track_nonaffine": True,
                        "steps": 200, "ns_per_particle_step": 90.0, "spread": 0.01,
                        "contacts_per_particle": 2.1, "memory_bytes_per_particle": 900.0}],
              "startup": {"cold_compile_s": 30.0, "cached_start_s": 2.0},
              "yade": {"engine": "yade", "n": 1000, "threads": 1, "steps": 200,
                       "ns_per_particle_step": 900.0, "runs": 3, "ratio_to_reference": 10.0,
                       "ratio_min": 9.0, "ratio_max": 12.0}}
    assert checked(result, "bench", tmp_path / "bench.json") is result
    result["yade"]["runs"] = "three"
    with pytest.raises(ResultFileError, match=r"yade\.runs"):
        checked(result, "bench", tmp_path / "bench.json")


# -------------------------------------------------------------------------------------- CLI
def test_harness_schema_prints_the_result_models(capsys):
    from harness.cli import main

    assert main(["schema", "comparison"]) == 0
    schema = json.loads(capsys.readouterr().out)
    assert schema["$defs"]["CheckStatus"]["enum"] == ["pass", "fail", "not computed"]
    assert schema["properties"]["schema"]["const"] == COMPARISON_SCHEMA
    assert {"checks", "passed", "n_checks", "case_hash"} <= set(schema["required"])
    for kind, model in MODELS.items():
        assert main(["schema", kind]) == 0
        assert json.loads(capsys.readouterr().out) == model.model_json_schema(by_alias=True)
    assert main(["schema"]) == 0            # alone: the case file schema, as before
    from harness.case import Case

    assert json.loads(capsys.readouterr().out) == Case.model_json_schema()
    assert set(Summary.model_json_schema(by_alias=True)["required"]) >= {"schema", "observables", "curves"}


def test_a_version_1_comparison_is_read_as_version_2():
    """Committed comparisons of version 1 (reference against yade only) migrate in memory."""
    path = REPORTS / "paper" / "paper_dt_yade_1000" / "comparison.json"
    assert json.loads(path.read_text())["schema"] == "harness.comparison/1"
    got = load_result(path, "comparison")
    assert got["schema"] == "harness.comparison/2"
    assert {k: v for k, v in got.items() if k != "schema"} == \
        {k: v for k, v in json.loads(path.read_text()).items() if k != "schema"}
