"""Running sweeps: the result table and resume, the executors (serial, process pool, Dask
LocalCluster) giving the same rows, the checks before the first case, the progress line and
the envelope grids."""

from __future__ import annotations

import io
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import cloudpickle
import numpy as np
import pandas as pd
import pytest
import yaml

from ship_gnc_common.errors import ConfigError
from ship_gnc_sim.sweep import (
    GraphRunner,
    Progress,
    ResultTable,
    check_cases,
    result_row,
    run_case_direct,
    run_dask,
    run_pool,
    run_sweep,
    table_columns,
)
from ship_gnc_sim.sweep_report import envelope_grids, per_axis, write_envelope_figures
from ship_gnc_sim.sweep_study import load_study

# Dask workers are separate processes that cannot import this test module: ship its runners
cloudpickle.register_pickle_by_value(sys.modules[__name__])

REPO = Path(__file__).resolve().parents[3]  # src/<package>/test/ -> the repository
PRESETS = REPO / "config" / "studies" / "presets.yaml"


def study_file(tmp_path: Path, body: dict, scenario: str = "open_water_step") -> Path:
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump({"sweep": {"name": "t", "scenario": str(REPO / "config" / "scenarios" /
                                                                          f"{scenario}.yaml"), **body}},
                                   sort_keys=False))
    return path


def formula_runner(case):
    """A case runner whose row is a known function of the case (no simulation): what the
    executors and the table must carry unchanged."""
    speed = float(case.values.get("current_speed_mps", 0.0))
    seed = int(case.values.get("noise_seed", 0))
    outcome = "docked" if speed < 0.6 else "time limit"
    report = {"min_hull_clearance_m": 10.0 - 5.0 * speed + 0.001 * seed, "time_to_dock_s": 100.0 + seed}
    return result_row(case, outcome, 0 if outcome == "docked" else 1, report, 600.0, 0.0)


def small_study(tmp_path):
    return load_study(study_file(tmp_path, {"grid": {"current_speed_mps": [0.0, 0.5, 1.0],
                                                     "current_toward_deg": [0.0, 90.0, 180.0, 270.0],
                                                     "noise_seed": [1, 2]}}), PRESETS)


def comparable(table: Path) -> pd.DataFrame:
    frame = pd.read_csv(table).drop(columns=["worker_pid", "worker_cases", "worker_rss_mb", "worker_peak_rss_mb",
                                             "wall_s", "cpu_s"])
    return frame.sort_values("index").reset_index(drop=True)


@pytest.mark.slow
def test_serial_pool_and_dask_run_the_same_cases_to_the_same_table(tmp_path):
    """Real direct runs (short open-water dockings under current and noise): the process
    pool and a Dask LocalCluster give exactly the rows of running them one by one here."""
    study = load_study(study_file(tmp_path, {"base": {"limits": {"time_s": 300.0}},
                                             "grid": {"current_speed_mps": [0.2, 0.4],
                                                      "current_toward_deg": [90.0, 270.0],
                                                      "noise_seed": [1]}}), PRESETS)
    tables = {}
    for name, options in (("serial", {"workers": 1}), ("pool", {"workers": 2}),
                          ("dask", {"workers": 2, "dask": "local"})):
        done = run_sweep(study, tmp_path / name, run_case_direct, **options)
        assert (done.total, done.resumed, done.ran) == (4, 0, 4)
        tables[name] = comparable(done.table)
    serial = tables["serial"]
    assert list(serial["index"]) == [0, 1, 2, 3]
    assert set(serial["outcome"]) <= {"docked", "time limit", "collision"}
    assert serial["sim_s"].notna().all() and serial["min_hull_clearance_m"].notna().all()
    assert (pd.read_csv(tmp_path / "pool" / "results.csv")["cpu_s"] > 0).all()
    assert serial["final_position_error_m"].nunique() == 4  # the cases really differ
    pd.testing.assert_frame_equal(serial, tables["pool"])
    pd.testing.assert_frame_equal(serial, tables["dask"])
    pids = pd.read_csv(tmp_path / "pool" / "results.csv")["worker_pid"]
    assert os.getpid() not in set(pids)


@pytest.mark.slow
def test_pool_and_dask_yield_rows_as_cases_finish(tmp_path):
    study = small_study(tmp_path)
    seen = [row["case_id"] for row in run_pool(study.cases[:6], formula_runner, 2)]
    assert sorted(seen) == sorted(c.case_id for c in study.cases[:6])
    seen = [row["case_id"] for row in run_dask(study.cases[:4], formula_runner, "local", 1)]
    assert sorted(seen) == sorted(c.case_id for c in study.cases[:4])


@pytest.mark.slow
def test_dask_by_scheduler_address_runs_on_that_cluster(tmp_path):
    from distributed import LocalCluster

    study = small_study(tmp_path)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        rows = list(run_dask(study.cases[:3], formula_runner, cluster.scheduler_address, 1))
        worker_pids = {w.pid for w in cluster.workers.values() if getattr(w, "pid", None)}
    assert sorted(r["index"] for r in rows) == [0, 1, 2]
    assert {r["worker_pid"] for r in rows} <= worker_pids and os.getpid() not in {r["worker_pid"] for r in rows}


def raising_runner(case):
    if case.index == 2:
        raise ValueError("case two is broken")
    return formula_runner(case)


@pytest.mark.slow
def test_a_runner_that_raises_makes_an_error_row_and_the_rest_run(tmp_path):
    study = small_study(tmp_path)
    rows = {r["index"]: r for r in run_pool(study.cases[:5], raising_runner, 2)}
    assert sorted(rows) == [0, 1, 2, 3, 4]
    assert rows[2]["outcome"] == "error" and "case two is broken" in rows[2]["error"]
    assert all(rows[i]["outcome"] == "docked" for i in (0, 1, 3, 4))


def test_resume_runs_only_what_the_table_lacks_and_a_cut_last_line_runs_again(tmp_path):
    study = small_study(tmp_path)
    out = tmp_path / "out"
    first = run_sweep(study, out, formula_runner, workers=1)
    text = first.table.read_text()
    lines = text.splitlines(keepends=True)
    kept = 1 + 10  # the header and ten rows, then half of the eleventh, as a kill would leave it
    first.table.write_text("".join(lines[:kept]) + lines[kept][: len(lines[kept]) // 2])
    calls = []

    def counting(case):
        calls.append(case.index)
        return formula_runner(case)

    again = run_sweep(study, out, counting, workers=1)
    assert (again.resumed, again.ran) == (10, 14)
    done_before = set(pd.read_csv(io.StringIO("".join(lines[:kept])))["index"])
    assert set(calls) == set(range(24)) - done_before
    table = pd.read_csv(first.table)
    assert len(table) == 24 and table["case_id"].is_unique
    third = run_sweep(study, out, counting, workers=1)
    assert (third.resumed, third.ran) == (24, 0)


def test_a_table_from_another_study_is_refused(tmp_path):
    study = small_study(tmp_path)
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "results.csv").write_text("index,case_id,wind\n0,abc,1\n")
    with pytest.raises(ConfigError, match="results.csv: key 'header': the table has other columns"):
        run_sweep(study, tmp_path / "out", formula_runner, workers=1)
    assert run_sweep(study, tmp_path / "out", formula_runner, workers=1, restart=True).ran == 24


def test_table_rows_are_on_disk_as_soon_as_appended(tmp_path):
    table = ResultTable(tmp_path / "r.csv", ["index", "case_id", "outcome", "x"])
    assert table.open() == set()
    table.append({"index": 0, "case_id": "a", "outcome": "docked", "x": 0.1})
    assert (tmp_path / "r.csv").read_text() == "index,case_id,outcome,x\n0,a,docked,0.1\n"
    table.append({"index": 1, "case_id": "b", "outcome": "collision: quay 2", "x": float("nan")})
    assert (tmp_path / "r.csv").read_text().splitlines()[-1] == "1,b,collision: quay 2,"
    table.close()
    assert ResultTable(tmp_path / "r.csv", ["index", "case_id", "outcome", "x"]).open() == {"a", "b"}


def test_cases_are_checked_before_the_first_runs(tmp_path):
    ok = load_study(study_file(tmp_path, {"grid": {"current_speed_mps": [0.0, 0.5]}}), PRESETS)
    check_cases(ok)
    from ship_guidance.harbour_map import load_map

    land = load_map(REPO / "config" / "maps" / "helsinki_south_harbour.geojson").land.representative_point()
    on_land = load_study(study_file(tmp_path, {"grid": {"start": [
        {"x_east_m": 150.0, "y_north_m": -2200.0, "heading_nautical_deg": 350.0},
        {"x_east_m": land.x, "y_north_m": land.y, "heading_nautical_deg": 0.0}]}}, "south_harbour"), PRESETS)
    with pytest.raises(ConfigError) as err:
        check_cases(on_land)
    assert str(err.value).startswith(f"{on_land.source}: key 'case 1 (")
    assert "\n" not in str(err.value)
    unknown = load_study(study_file(tmp_path, {"grid": {"mpc.horizon_step": [10]}}), PRESETS)
    with pytest.raises(ConfigError, match=r"key 'case 0 .*mpc.horizon_step: unknown mpc parameter"):
        check_cases(unknown)
    wrong_type = load_study(study_file(tmp_path, {"grid": {"mpc.horizon_steps": ["ten"]}}), PRESETS)
    with pytest.raises(ConfigError, match="horizon_steps"):
        check_cases(wrong_type)


def test_progress_line_counts_rate_eta_and_outcomes():
    stream = io.StringIO()
    progress = Progress(10, 4, stream, period_s=0.0)
    progress.update({"outcome": "docked"})
    progress.update({"outcome": "collision: the hull touches quay 1"})
    line = stream.getvalue().splitlines()[-1]
    assert "6/10 cases, 4 from before" in line
    assert "/s" in line and "ETA" in line
    assert "collision 1" in line and "docked 1" in line


@pytest.mark.slow
def test_envelope_cells_hold_the_share_docked_and_the_smallest_clearance(tmp_path):
    frame = pd.DataFrame({
        "current_speed_mps": [0.0, 0.0, 0.5, 0.5, 0.5, 1.0],
        "current_toward_deg": [0.0, 90.0, 90.0, 90.0, 270.0, 90.0],
        "outcome": ["docked", "docked", "docked", "collision", "time limit", "docked"],
        "min_hull_clearance_m": [5.0, 4.0, 3.0, -0.0, 2.5, np.nan],
        "time_to_dock_s": [100.0, 110.0, 120.0, np.nan, np.nan, 130.0], "wall_s": [0.1] * 6,
        "current": ["a", "b", "c", "d", "e", "f"]})
    grids = envelope_grids(frame)
    assert grids["speed_edges"].tolist() == [0.0, 0.25, 0.75, 1.25]
    directions = [0.0, 90.0, 270.0]
    j = {d: directions.index(d) for d in directions}
    assert grids["cases"][1, j[90.0]] == 2 and grids["docked_share"][1, j[90.0]] == 0.5
    assert grids["min_hull_clearance_m"][1, j[90.0]] == 0.0 and grids["collisions"][1, j[90.0]] == 1
    assert grids["docked_share"][1, j[270.0]] == 0.0
    assert np.isnan(grids["docked_share"][0, j[270.0]]) and grids["cases"][0, j[270.0]] == 0
    assert np.isnan(grids["min_hull_clearance_m"][2, j[90.0]]) and grids["docked_share"][2, j[90.0]] == 1.0
    paths = write_envelope_figures(frame, tmp_path, "t")
    assert [p.name for p in paths] == ["envelope_outcome.png", "envelope_clearance.png"]
    assert all(p.stat().st_size > 10_000 for p in paths)
    by_speed = per_axis(frame, ["current_speed_mps"]).set_index("value")
    assert by_speed.loc[0.5, "cases"] == 3 and by_speed.loc[0.5, "collisions"] == 1
    assert by_speed.loc[0.5, "docked_share"] == pytest.approx(1 / 3, abs=1e-3)


def test_many_random_directions_are_binned_around_the_circle(tmp_path):
    rng = np.random.default_rng(3)
    frame = pd.DataFrame({"current_speed_mps": rng.uniform(0, 1, 300), "current_toward_deg": rng.uniform(0, 360, 300),
                          "outcome": ["docked"] * 300, "min_hull_clearance_m": rng.uniform(1, 9, 300)})
    grids = envelope_grids(frame)
    assert grids["toward_edges"][0] == 0.0 and grids["toward_edges"][-1] == 360.0
    assert grids["cases"].sum() == 300


def test_table_columns_put_the_axes_before_the_results(tmp_path):
    study = small_study(tmp_path)
    columns = table_columns(study)
    assert columns[:6] == ["index", "case_id", "study", "current_speed_mps", "current_toward_deg", "noise_seed"]
    assert columns.count("current_speed_mps") == 1 and columns[-1] == "error"
    named = load_study(study_file(tmp_path, {"grid": {"wind_speed_mps": [1.0]}}), PRESETS)
    assert table_columns(named)[:6] == ["index", "case_id", "study", "wind_speed_mps", "current_speed_mps",
                                        "current_toward_deg"]


def sweep_command(*args: str) -> list[str]:
    from ship_gnc_common.executables import executable_path

    return [str(executable_path("ship_gnc_bringup", "ship-gnc")), "sweep", *args]


def data_rows(table: Path) -> int:
    return max(table.read_text().count("\n") - 1, 0) if table.is_file() else 0


@pytest.mark.graph
def test_a_sweep_killed_mid_way_resumes_where_it_stopped(tmp_path):
    study = load_study(REPO / "config" / "studies" / "open_water_quick.yaml", PRESETS)
    out = tmp_path / "out"
    table = out / "results.csv"
    proc = subprocess.Popen(sweep_command("open_water_quick", "--out", str(out), "--workers", "2",
                                          "--no-figures"),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 120.0
        while data_rows(table) < 3 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        assert proc.poll() is None, "the sweep ended before it could be killed"
        os.killpg(proc.pid, signal.SIGKILL)  # the command, its fork server and its workers
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    before = pd.read_csv(io.StringIO(table.read_text()[: table.read_text().rfind("\n") + 1]))
    assert 3 <= len(before) < len(study.cases)
    done = subprocess.run(sweep_command("open_water_quick", "--out", str(out)), capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr
    after = pd.read_csv(table)
    assert len(after) == len(study.cases) and after["case_id"].is_unique
    assert set(after["case_id"]) == {c.case_id for c in study.cases}
    kept = after[after["case_id"].isin(before["case_id"])]
    # the rows of the first run stay as they were, run by its workers; the rest are new
    pd.testing.assert_frame_equal(kept.reset_index(drop=True), before.reset_index(drop=True))
    assert set(after.loc[~after["case_id"].isin(before["case_id"]), "worker_pid"]).isdisjoint(before["worker_pid"])
    assert f"{len(before)} were already in the table" in done.stdout
    assert (out / "envelope_outcome.png").is_file() and (out / "envelope_clearance.png").is_file()
    summary = (out / "summary.txt").read_text()
    assert f"{len(study.cases)} cases" in summary


@pytest.mark.graph
def test_ctrl_c_stops_the_sweep_and_its_workers_and_keeps_the_table(tmp_path):
    import psutil

    out = tmp_path / "out"
    table = out / "results.csv"
    proc = subprocess.Popen(sweep_command("open_water_quick", "--out", str(out), "--workers", "2"),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        deadline = time.monotonic() + 120.0
        while data_rows(table) < 2 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        assert proc.poll() is None, "the sweep ended before it could be interrupted"
        proc.send_signal(signal.SIGINT)  # what Ctrl-C sends
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130
    assert "run the same command to resume" in err
    rows = pd.read_csv(table)
    assert 2 <= len(rows) < 24 and rows["case_id"].is_unique and (rows["outcome"] != "error").all()

    def alive(pid: int) -> bool:
        return psutil.pid_exists(pid) and psutil.Process(pid).status() != psutil.STATUS_ZOMBIE

    workers = set(rows["worker_pid"])  # the workers that ran cases: stopped with the command
    deadline = time.monotonic() + 10.0
    while any(alive(p) for p in workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not [p for p in workers if alive(p)]


@pytest.mark.graph
def test_a_bad_study_file_stops_the_command_before_any_case(tmp_path):
    path = study_file(tmp_path, {"grid": {"current_speed_mps": [0.1, 9.0]}})
    done = subprocess.run(sweep_command(str(path), "--out", str(tmp_path / "out")), capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "sweep.grid.current_speed_mps" in lines[0] and "[0, 5] m/s" in lines[0]
    assert not (tmp_path / "out").exists()


@pytest.mark.graph
def test_the_graph_runs_a_case_as_the_direct_simulator_does(tmp_path):
    """--graph: the case through ship-gnc run's processes; outcome and figures from its
    report.json, equal to the direct run of the same case."""
    # the plant waits for each command as long as a live graph may take (test_docking_run's
    # PATIENT_PLANT): compared step by step, a silent missed step would be a different run
    study = load_study(study_file(tmp_path, {"base": {"limits": {"time_s": 400.0},
                                                      "plant": {"lockstep_wait_timeout_s": 120.0}},
                                             "grid": {"current_speed_mps": [0.3], "current_toward_deg": [90.0]}}),
                       PRESETS)
    check_cases(study, graph=True)
    case = study.cases[0]
    runner = GraphRunner(str(tmp_path / "graph"))
    graph = runner(case)
    direct = run_case_direct(case)
    report = runner.case_dir(case) / "run" / "report.json"
    assert report.is_file() and graph["error"] == ""
    assert graph["outcome"] == direct["outcome"] == "docked"
    assert graph["exit_code"] == direct["exit_code"] == 0
    for key in ("time_to_dock_s", "waypoint_switches"):
        assert graph[key] == direct[key], key
    # the graph's bag goes on for a few steps after docking (its report reads the bag's end):
    # sim time and final error move with that stop; the clearance is the least over a run that
    # holds the direct one (same steps, same truth) and more, so it is no larger, and smaller by
    # at most what a docked ship's hull points (turning too) can move in the extra time, < 1 m/s
    assert graph["sim_s"] >= direct["sim_s"] >= graph["time_to_dock_s"]
    extra_s = graph["sim_s"] - direct["sim_s"]
    assert direct["min_hull_clearance_m"] - extra_s * 1.0 - 1e-6 <= graph["min_hull_clearance_m"] \
        <= direct["min_hull_clearance_m"] + 1e-6


def test_the_fork_servers_module_loads_the_compiled_kernels_for_the_workers():
    from ship_gnc_model.dynamics import compiled_rk4
    from ship_gnc_sim import sweep_worker
    from ship_guidance.corridor_cuts import compiled_cut_kernel

    assert sweep_worker.warm_compiled_plant() and sweep_worker.warm_compiled_corridor()
    # compiled (or loaded from numba's cache) before any case, for the types the blocks pass
    assert compiled_rk4().signatures and compiled_cut_kernel().signatures
