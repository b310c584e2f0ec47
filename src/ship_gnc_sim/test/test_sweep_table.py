"""The sweep table under attack (issue 18, item 5): every row carries its study's hash, so a
resume never takes over another study's table (same columns or not) nor counts a row twice;
a garbage line is skipped and said, never a crash of the summary; a disk error is an
OutputError (the command's recorder-failed exit code, tests/test_sweep_kill.py)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
import yaml

from ship_gnc_common.errors import ConfigError
from ship_gnc_sim.sweep import OutputError, ResultTable, result_row, run_sweep, table_columns
from ship_gnc_sim.sweep_report import read_table, summary_text
from ship_gnc_sim.sweep_study import load_study

REPO = Path(__file__).resolve().parents[3]  # src/<package>/test/ -> the repository
SCENARIO = str(REPO / "config" / "scenarios" / "open_water_step.yaml")
PRESETS = REPO / "config" / "studies" / "presets.yaml"


def make_study(tmp_path: Path, body: dict, file: str = "study.yaml", name: str = "t"):
    path = tmp_path / file
    path.write_text(yaml.safe_dump({"sweep": {"name": name, "scenario": SCENARIO, **body}}, sort_keys=False))
    return load_study(path, PRESETS)


def formula_runner(case):
    """A row that is a known function of the case (no simulation)."""
    speed = float(case.values.get("current_speed_mps", 0.0))
    outcome = "docked" if speed < 0.6 else "time limit"
    return result_row(case, outcome, 0 if outcome == "docked" else 1, {"min_hull_clearance_m": 10.0 - speed,
                                                                        "time_to_dock_s": 100.0}, 600.0, 0.0)


GRID = {"grid": {"current_speed_mps": [0.0, 0.5, 1.0], "current_toward_deg": [0.0, 180.0]}}


def test_every_row_carries_the_study_hash_and_it_names_the_definition(tmp_path):
    study = make_study(tmp_path, GRID)
    assert table_columns(study)[:3] == ["index", "case_id", "study"]
    done = run_sweep(study, tmp_path / "out", formula_runner, workers=1)
    table = pd.read_csv(done.table, dtype={"study": str})
    assert (table["study"] == study.study_hash).all() and len(study.study_hash) == 16
    assert make_study(tmp_path, GRID, "again.yaml").study_hash == study.study_hash  # same definition
    for other in ({"grid": {"current_speed_mps": [0.0, 0.5, 1.1], "current_toward_deg": [0.0, 180.0]}},
                  {**GRID, "base": {"limits": {"time_s": 100.0}}}):
        assert make_study(tmp_path, other, "other.yaml").study_hash != study.study_hash
    assert make_study(tmp_path, GRID, "renamed.yaml", name="u").study_hash != study.study_hash


def test_a_resume_never_takes_over_another_studys_table_with_the_same_columns(tmp_path):
    first = make_study(tmp_path, GRID)
    out = tmp_path / "out"
    run_sweep(first, out, formula_runner, workers=1)
    before = (out / "results.csv").read_text()
    # the same axes (so the same columns), other values: another study
    other = make_study(tmp_path, {"grid": {"current_speed_mps": [0.2, 0.3], "current_toward_deg": [90.0]}},
                       "other.yaml")
    assert table_columns(other) == table_columns(first)
    with pytest.raises(ConfigError) as err:
        run_sweep(other, out, formula_runner, workers=1)
    assert "key 'study': 6 rows are of another study" in str(err.value) and other.study_hash in str(err.value)
    assert (out / "results.csv").read_text() == before  # nothing appended
    assert run_sweep(other, out, formula_runner, workers=1, restart=True).ran == 2


def test_a_grown_study_resumes_its_earlier_rows(tmp_path):
    axes = {"current_speed_mps": {"uniform": [0.0, 1.0]}}
    small = make_study(tmp_path, {"random": {"draws": 4, "seed": 3, "axes": axes}})
    out = tmp_path / "out"
    run_sweep(small, out, formula_runner, workers=1)
    grown = make_study(tmp_path, {"random": {"draws": 7, "seed": 3, "axes": axes}}, "grown.yaml")
    assert grown.study_hash != small.study_hash
    again = run_sweep(grown, out, formula_runner, workers=1)
    assert (again.resumed, again.ran) == (4, 3)
    frame = read_table(again.table, grown)
    assert len(frame) == 7 and frame["case_id"].is_unique and not frame.attrs["skipped"]


def test_a_duplicated_row_is_counted_once_and_said(tmp_path, capsys):
    study = make_study(tmp_path, GRID)
    out = tmp_path / "out"
    done = run_sweep(study, out, formula_runner, workers=1)
    lines = done.table.read_text().splitlines(keepends=True)
    done.table.write_text("".join(lines + [lines[3], lines[3]]))  # row of case 2, twice more
    again = run_sweep(study, out, formula_runner, workers=1)
    assert (again.resumed, again.ran) == (6, 0)
    err = capsys.readouterr().err
    assert "2 lines skipped, not counted" in err and "line 8: a second row of case" in err and "(line 4 counts)" in err
    frame = read_table(done.table, study)
    assert len(frame) == 6 and frame["case_id"].is_unique
    assert summary_text(frame, list(study.axes)).startswith("6 cases")
    assert [n for n, _ in frame.attrs["skipped"]] == [8, 9]


def _set(column: str, value: str):
    def change(cells: dict, study) -> str:
        cells[column] = value
        return ",".join(cells.values()) + "\n"
    return change


@pytest.mark.parametrize("garbage, why", [
    (lambda cells, study: "x,y,z\n", "3 fields"),
    (_set("sim_s", "lots"), "sim_s 'lots' is not a number"),
    (_set("outcome", ""), "no outcome"),
    (_set("index", "seven"), "is not a case number"),
    (lambda cells, study: _set("case_id", cells["case_id"].upper())(cells, study), "not 16 hex digits"),
    (_set("case_id", "0123456789abcdef"), "is not a case of this study"),
    (_set("index", "0"), "is not the index of case"),
    (lambda cells, study: '"an unterminated,quote\n', "1 fields"),
])
def test_a_garbage_row_is_skipped_and_said_and_the_summary_still_works(tmp_path, garbage, why):
    study = make_study(tmp_path, GRID)
    out = tmp_path / "out"
    done = run_sweep(study, out, formula_runner, workers=1)
    lines = done.table.read_text().splitlines(keepends=True)
    cells = dict(zip(table_columns(study), lines[-1].rstrip("\n").split(",")))
    assert cells["index"] != "0"
    done.table.write_text("".join(lines[:-1]) + garbage(cells, study))  # the last case's row is garbage
    again = run_sweep(study, out, formula_runner, workers=1)
    assert (again.resumed, again.ran) == (5, 1)  # the case whose row is garbage runs again
    frame = read_table(done.table, study)
    assert len(frame) == 6 and frame["case_id"].is_unique
    assert frame.attrs["skipped"] and why in frame.attrs["skipped"][0][1], frame.attrs["skipped"]
    assert summary_text(frame, list(study.axes)).startswith("6 cases")
    assert frame["sim_s"].dtype.kind == "f"


def test_a_table_that_is_not_text_is_refused(tmp_path):
    study = make_study(tmp_path, GRID)
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "results.csv").write_bytes(b"\xff\xfe\x00garbage\n")
    with pytest.raises(ConfigError, match="key 'table': not UTF-8 text"):
        run_sweep(study, tmp_path / "out", formula_runner, workers=1)


def test_a_write_error_is_an_output_error(tmp_path):
    study = make_study(tmp_path, GRID)
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.csv").symlink_to("/dev/full")  # every write: ENOSPC
    with pytest.raises(OutputError, match="results.csv: a row could not be written: .*No space left"):
        run_sweep(study, out, formula_runner, workers=1)
    table = ResultTable(tmp_path / "file" / "results.csv", table_columns(study), study)
    (tmp_path / "file").write_text("a file where the directory should be")
    with pytest.raises(OutputError, match="cannot be read or written"):
        table.open()
