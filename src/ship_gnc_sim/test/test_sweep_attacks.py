"""Hostile sweep studies and options (issue 18, item 5): each is refused before anything is
expanded or run, in one line naming file, key and what is accepted, exit 2; none writes
outside the working directory.  Pure checks call ``load_study``; the command-line ones run
the real ``ship-gnc sweep --check`` (it checks everything and runs nothing)."""

from __future__ import annotations

import subprocess
import time
from pathlib import Path

import pytest
import yaml

from ship_gnc_common.errors import ConfigError
from ship_gnc_sim import sweep_study
from ship_gnc_sim.sweep import check_dask_address
from ship_gnc_sim.sweep_study import MAX_CASES, load_study

pytestmark = pytest.mark.graph  # starts processes

REPO = Path(__file__).resolve().parents[3]  # src/<package>/test/ -> the repository
SCENARIO = str(REPO / "config" / "scenarios" / "open_water_step.yaml")
PRESETS = REPO / "config" / "studies" / "presets.yaml"


def study_text(body: dict, name: object = "t") -> str:
    return yaml.safe_dump({"sweep": {"name": name, "scenario": SCENARIO, **body}}, sort_keys=False)


def refused(tmp_path: Path, text: str) -> str:
    path = tmp_path / "study.yaml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    with pytest.raises(ConfigError) as err:
        load_study(path, PRESETS)
    message = str(err.value)
    assert "\n" not in message and message.startswith(f"{path}: key '")
    message.encode("utf-8")  # printable: no lone surrogate in the message itself
    return message


@pytest.mark.parametrize("body, key, words", [
    ({"grid": {"noise_seed": [float("nan")]}}, "sweep.grid.noise_seed[0]", "not a finite number"),
    ({"grid": {"current_speed_mps": {"start": float("nan"), "stop": 1.0, "step": 0.1}}},
     "sweep.grid.current_speed_mps.start", "not a finite number"),
    ({"grid": {"current_speed_mps": {"start": 0.0, "stop": float("inf"), "step": 0.1}}},
     "sweep.grid.current_speed_mps.stop", "not a finite number"),
    ({"grid": {"wind_speed_mps": [float("-inf")]}}, "sweep.grid.wind_speed_mps[0]", "not a finite number"),
    ({"grid": {"noise_seed": [10**30]}}, "sweep.grid.noise_seed[0]", "integers must lie in [-2^63, 2^63-1]"),
    ({"grid": {"noise_seed": [2**40]}}, "sweep.grid.noise_seed", "an integer in [0, 2147483647]"),
    ({"base": {"limits": {"time_s": float("nan")}}, "grid": {"estimator": [True]}}, "sweep.base.limits.time_s",
     "not a finite number"),
    ({"grid": {"start": [{"x_east_m": float("nan"), "y_north_m": 0.0, "heading_nautical_deg": 0.0}]}},
     "sweep.grid.start[0].x_east_m", "not a finite number"),
    ({"grid": {"current_speed_mps": {"start": 0.0, "stop": 1.0, "step": 1e-9}}}, "sweep.grid.current_speed_mps",
     "at most 10000"),
    ({"grid": {"current_speed_mps": {"start": 0.0, "stop": 1.0, "step": 1e-300}}}, "sweep.grid.current_speed_mps",
     "at most 10000"),
    ({"grid": {"bias_east_n": {"start": -1e308, "stop": 1e308, "step": 1.0}}}, "sweep.grid.bias_east_n",
     "at most 10000"),
    ({"grid": {"current_speed_mps": {"start": 0.0, "stop": 1.0, "num": 10**9}}}, "sweep.grid.current_speed_mps",
     "'num' must be in [1, 10000]"),
    ({"random": {"draws": 5, "axes": {"mpc.horizon_steps": {"integers": [0, 10**30]}}}},
     "sweep.random.axes.mpc.horizon_steps.integers[1]", "integers must lie"),
    ({"random": {"draws": 5, "axes": {"guidance.safety_margin_m": {"uniform": [-1e308, 1e308]}}}},
     "sweep.random.axes.guidance.safety_margin_m", "high - low must be a finite number"),
    ({"random": {"draws": 10**7, "axes": {"wind_speed_mps": {"uniform": [0.0, 1.0]}}}}, "sweep.random",
     f"'draws' must be in [1, {MAX_CASES}]"),
    ({"random": {"draws": "many", "axes": {"wind_speed_mps": {"uniform": [0.0, 1.0]}}}}, "sweep.random.draws",
     "valid integer"),
    ({"grid": [1, 2]}, "sweep.grid", "valid dictionary"),
    ({"grid": {"current_speed_mps": "fast"}}, "sweep.grid.current_speed_mps", "a non-empty list of values"),
    ({"grid": {"estimator": [True]}, "cases": {"a": 1}}, "sweep.cases", "valid list"),
])
def test_a_hostile_value_is_refused_naming_its_key(tmp_path, body, key, words):
    message = refused(tmp_path, study_text(body))
    assert f"key '{key}" in message, message
    assert words in message, message


def test_a_huge_grid_is_counted_not_expanded(tmp_path, monkeypatch):
    """10^7 cases from seven 10-value axes, and a 10^4 x 10^4 grid of ranges: refused from
    the axes' lengths; neither a range's values nor the product is ever made."""
    def never(*args, **kwargs):
        raise AssertionError("expanded before the case count was checked")

    monkeypatch.setattr(sweep_study.RangeSpec, "values", never)
    monkeypatch.setattr(sweep_study.itertools, "product", never)
    axes = ("current_speed_mps", "current_toward_deg", "wind_speed_mps", "wind_from_deg", "bias_north_n",
            "bias_east_n", "bias_yaw_nm")
    grid = {axis: [0.1 * k for k in range(10)] for axis in axes}
    started = time.monotonic()
    message = refused(tmp_path, study_text({"grid": grid}))
    assert "10000000 cases" in message and f"at most {MAX_CASES}" in message and "key 'sweep'" in message
    ranges = {"current_speed_mps": {"start": 0.0, "stop": 5.0, "num": 10_000},
              "current_toward_deg": {"start": 0.0, "stop": 359.0, "num": 10_000}}
    message = refused(tmp_path, study_text({"grid": ranges, "random": {
        "draws": 100_000, "axes": {"noise_seed": {"integers": [0, 9]}}}}))
    assert "10000000000000 cases" in message
    assert time.monotonic() - started < 10.0  # a hang bound, not a speed goal (milliseconds here)


@pytest.mark.parametrize("name", ["../x", "a/b", "/tmp/x", ".", "..", "", ".hidden", "x" * 129, "a b", "tab\there",
                                  "nul\x00", "caf\u00e9", 7, None, ["x"]])
def test_a_name_must_be_one_safe_path_component(tmp_path, name):
    message = refused(tmp_path, study_text({"grid": {"estimator": [True]}}, name=name))
    assert "key 'sweep.name'" in message, message


def test_a_surrogate_character_anywhere_is_a_clean_error(tmp_path):
    for body, name in (({"grid": {"estimator": [True]}}, "bad\ud800name"),
                       ({"cases": [{"name": "calm\udcff"}]}, "t"),
                       ({"grid": {"vessel": ["ropax\ud83d"]}}, "t"),
                       ({"description": "\udfff", "grid": {"estimator": [True]}}, "t")):
        message = refused(tmp_path, study_text(body, name=name))
        assert "lone surrogate" in message, message


def test_a_dask_address_is_local_or_a_scheduler_url():
    for good in ("local", "tcp://127.0.0.1:8786", "tls://scheduler.example.org:8786", "tcp://[::1]:8786"):
        check_dask_address(good)
    for bad in ("garbage://x", "tcp:/x", "tcp://", "tcp://host:99999", "", "local ", "http://x:1",
                "tcp://a b:1", "tcp://x:1\ud800"):
        with pytest.raises(ConfigError, match=r"^--dask: key 'dask': .* is not 'local' or a scheduler address"):
            check_dask_address(bad)


def sweep_command(*args: str) -> list[str]:
    from ship_gnc_bringup.harness import executable_path

    return [str(executable_path("ship_gnc_bringup", "ship-gnc")), "sweep", *args]


def run_cli(cwd: Path, *args: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
    return subprocess.run(sweep_command(*args), capture_output=True, text=True, timeout=timeout, cwd=cwd,
                          errors="backslashreplace")


def one_line_refusal(done: subprocess.CompletedProcess, *words: str) -> str:
    assert done.returncode == 2, (done.returncode, done.stdout, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr + done.stdout, done.stderr
    for word in words:
        assert word in lines[0], lines[0]
    return lines[0]


def test_the_command_refuses_each_attack_in_one_line_and_writes_nothing(tmp_path):
    work = tmp_path / "work"
    work.mkdir()
    attacks = {
        "dotdot.yaml": (study_text({"grid": {"estimator": [True]}}, name="../x"), "sweep.name"),
        "surrogate.yaml": (study_text({"grid": {"estimator": [True]}}, name="a\ud800"), "sweep.name"),
        "nan_seed.yaml": (study_text({"grid": {"noise_seed": [float("nan")]}}), "sweep.grid.noise_seed[0]"),
        "nan_start.yaml": (study_text({"grid": {"current_speed_mps": {"start": float("nan"), "stop": 1.0,
                                                                      "step": 0.5}}}),
                           "sweep.grid.current_speed_mps.start"),
        "tiny_step.yaml": (study_text({"grid": {"current_speed_mps": {"start": 0.0, "stop": 1.0, "step": 1e-9}}}),
                           "sweep.grid.current_speed_mps"),
        "huge_grid.yaml": (study_text({"grid": {a: list(range(10)) for a in (
            "current_toward_deg", "wind_from_deg", "bias_north_n", "bias_east_n", "bias_yaw_nm", "noise_seed",
            "time_limit_s")}}), "sweep"),
    }
    for file, (text, key) in attacks.items():
        (tmp_path / file).write_text(text, encoding="utf-8", errors="surrogatepass")
        started = time.monotonic()
        done = run_cli(work, str(tmp_path / file))  # no --out: the default path comes from the name
        one_line_refusal(done, str(tmp_path / file), f"key '{key}")
        assert time.monotonic() - started < 60.0
    assert list(work.iterdir()) == []  # nothing written in the working directory
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([*attacks, "work"])  # nor beside it
    good = tmp_path / "good.yaml"
    good.write_text(study_text({"grid": {"current_speed_mps": [0.1, 0.2]}}))
    done = run_cli(work, str(good), "--dask", "garbage://x")
    one_line_refusal(done, "--dask", "garbage://x", "is not 'local' or a scheduler address")
    for workers in ("0", "-3", "100000"):
        one_line_refusal(run_cli(work, str(good), "--workers", workers), "--workers", "[1, 1024]")
    done = run_cli(work, str(good), "--check")
    assert done.returncode == 0 and "2 cases" in done.stdout and "checked, nothing run" in done.stdout, done.stderr
    assert list(work.iterdir()) == []


def test_a_scheduler_that_does_not_answer_is_a_clean_error(tmp_path):
    import socket

    with socket.socket() as probe:  # a port nothing listens on
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    good = tmp_path / "good.yaml"
    good.write_text(study_text({"grid": {"current_speed_mps": [0.1]}}))
    done = run_cli(tmp_path, str(good), "--out", str(tmp_path / "out"), "--dask", f"tcp://127.0.0.1:{port}")
    one_line_refusal(done, "--dask", f"no Dask scheduler answered at tcp://127.0.0.1:{port}")
