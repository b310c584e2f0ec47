"""A seeded fuzzer of hostile sweep studies (issue 18, item 5): valid studies mutated at a
random place with NaN, infinities, huge and negative numbers, wrong types, odd names and
oversized ranges, each put through ``ship-gnc sweep STUDY --check`` (everything done before
the first case; nothing runs).  Asserted for every study: no traceback, no hang (each answers
within a deadline), and each refusal is exit 2 in one line naming the file, the key and
what is accepted.

The studies run in one child process (``sweep_cli.main`` in a loop, the command's own entry
point and error handling) that answers one JSON line per study; the parent waits on each
line with a deadline, so a hang is seen, named and killed.  A few go through the installed
command too.  The seed is printed: SWEEP_FUZZ_SEED=N reruns one campaign."""

from __future__ import annotations

import copy
import json
import math
import os
import random
import re
import selectors
import subprocess
import sys
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[3]  # src/<package>/test/ -> the repository
SCENARIO = str(REPO / "config" / "scenarios" / "open_water_step.yaml")
STUDIES = 240
CASE_DEADLINE_S = 60.0  # a hang bound per study (they answer in milliseconds to ~1 s)
# what a refusal says is accepted: every message names a range, a type, a form or the known names
ACCEPTED = re.compile(r"\[|must|expected|at most|known|one of|give|a number|an integer|a non-empty|text|"
                      r"true or false|a pose|a name|a valid|should be|not a finite|a case is|is not 'local'|"
                      r"also in the grid|the same case|are named|unknown|name:|characters|split the study|"
                      r"no scenario file|is not a name|input|exactly|is not an? |outside the accepted range|"
                      r"does not combine|required", re.I)

HOSTILE_NUMBERS = [math.nan, math.inf, -math.inf, 1e308, -1e308, 10**30, -(10**30), 2**63, -1, -1e-300, 0, 1e-9,
                   1e12, -7.5, 2**31]
HOSTILE_VALUES = HOSTILE_NUMBERS + ["", "x" * 3000, "\ud800", "\x00", "a\nb", None, True, False, [], {}, [[1]],
                                    {"a": math.nan}, "../x", "/etc/passwd", "1e3", ".nan", [math.nan], "é"]
HOSTILE_NAMES = ["../x", "../../etc", "/tmp/abs", ".", "..", "", "a/b", "x" * 200, "a\ud800", "nul\x00", "new\nline",
                 " lead", "-dash", "ok_name", "con", "a b", 5, None, [], {"a": 1}, math.nan, "é"]
AXES = ["current_speed_mps", "current_toward_deg", "wind_speed_mps", "wind_from_deg", "bias_north_n", "noise_seed",
        "estimator", "vessel", "start", "time_limit_s", "weights", "switching", "guidance.safety_margin_m",
        "mpc.horizon_steps", "limits.time_s", "no_such_axis", "disturbances.current.variation_sigma_mps"]


def base_study(rng: random.Random) -> dict:
    """A valid small study (at most a few cases and scenario variants)."""
    body: dict = {"name": "fuzz", "scenario": SCENARIO, "base": {"limits": {"time_s": 300.0}}}
    kind = rng.choice(["grid", "random", "cases", "mixed"])
    if kind in ("grid", "mixed"):
        body["grid"] = {"current_speed_mps": [0.1, 0.3], "current_toward_deg": {"start": 0.0, "stop": 90.0,
                                                                                "step": 90.0}}
    if kind in ("random", "mixed"):
        body["random"] = {"draws": 3, "seed": 1, "axes": {"wind_speed_mps": {"uniform": [0.0, 10.0]},
                                                          "noise_seed": {"integers": [0, 99]}}}
    if kind == "cases":
        body["cases"] = [{"name": "calm"}, {"name": "east", "disturbances": {"current": {"speed_mps": 0.2}}}]
    return body


def _paths(value, prefix=()):
    """Every (path, value) inside a nested document, containers included."""
    yield prefix, value
    if isinstance(value, dict):
        for key, item in value.items():
            yield from _paths(item, (*prefix, key))
    elif isinstance(value, list):
        for index, item in enumerate(value):
            yield from _paths(item, (*prefix, index))


def _set(doc, path, value):
    target = doc
    for part in path[:-1]:
        target = target[part]
    target[path[-1]] = value


def mutate(rng: random.Random, body: dict) -> tuple[dict, str]:
    """One hostile change of a valid study, and what it was."""
    body = copy.deepcopy(body)
    move = rng.choice(["leaf", "leaf", "leaf", "name", "range", "huge", "axis", "draws", "structure", "extra"])
    if move == "leaf":
        path, _ = rng.choice([p for p in _paths(body) if p[0] and p[0] != ("scenario",)])
        value = rng.choice(HOSTILE_VALUES)
        _set(body, path, value)
        return body, f"{'.'.join(map(str, path))} = {value!r:.40}"
    if move == "name":
        body["name"] = rng.choice(HOSTILE_NAMES)
        return body, f"name = {body['name']!r:.40}"
    if move == "range":
        spec = {"start": rng.choice(HOSTILE_NUMBERS), "stop": rng.choice(HOSTILE_NUMBERS)}
        spec[rng.choice(["step", "num"])] = rng.choice(HOSTILE_NUMBERS + ["x", None, 10**9])
        body.setdefault("grid", {})[rng.choice(AXES)] = spec
        return body, f"range {spec!r:.60}"
    if move == "huge":  # many cases from few lines
        axes = rng.sample(AXES[:6], rng.randint(3, 6))
        body["grid"] = {a: list(range(rng.choice([10, 50, 100]))) for a in axes}
        return body, f"grid of {len(axes)} axes"
    if move == "axis":
        axis = rng.choice(AXES)
        values = [rng.choice(HOSTILE_VALUES) for _ in range(rng.randint(1, 3))]
        body.setdefault("grid", {})[axis] = values
        return body, f"grid.{axis} = {values!r:.60}"
    if move == "draws":
        draws = rng.choice(HOSTILE_NUMBERS + ["many", None, [], 10**7])
        body["random"] = {"draws": draws, "seed": rng.choice([1, -1, math.nan, 10**20, "s"]),
                          "axes": {rng.choice(AXES): {rng.choice(["uniform", "integers", "choice", "gauss"]):
                                                      [rng.choice(HOSTILE_NUMBERS), rng.choice(HOSTILE_NUMBERS)]}}}
        return body, f"random {body['random']!r:.60}"
    if move == "structure":
        key = rng.choice(["grid", "random", "cases", "base", "presets", "name", "scenario"])
        body[key] = rng.choice([[1, 2], 5, "text", None, {"x": {"y": math.nan}}, [{"name": None}], True])
        return body, f"{key} = {body[key]!r:.40}"
    key = rng.choice(["colour", "sweep", 7, "grid.x", "\ud800"])
    body[key] = 1
    return body, f"extra key {key!r}"


OPTIONS = [[], [], [], ["--workers", "0"], ["--workers", "-5"], ["--dask", "garbage://x"], ["--dask", "local"],
           ["--graph", "--dask", "local"], ["--workers", "3"]]


def campaign(seed: int, count: int, root: Path) -> list[dict]:
    rng = random.Random(seed)
    jobs = []
    for index in range(count):
        body, what = mutate(rng, base_study(rng))
        path = root / f"study_{index:03d}.yaml"
        text = yaml.safe_dump({"sweep": body}, sort_keys=False, allow_unicode=False)
        path.write_text(text, encoding="utf-8", errors="surrogatepass")
        jobs.append({"index": index, "path": str(path), "what": what, "options": rng.choice(OPTIONS),
                     "out": str(root / "out" / str(index))})
    return jobs


CHILD = r"""
import contextlib, io, json, sys, time, traceback
from ship_gnc_sim import sweep_cli

pytestmark = pytest.mark.graph  # starts processes
for line in sys.stdin:
    job = json.loads(line)
    out, err = io.StringIO(), io.StringIO()
    started = time.monotonic()
    crash = ""
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = sweep_cli.main([job["path"], "--check", "--out", job["out"], *job["options"]])
        except SystemExit as exc:  # argparse
            code = exc.code
        except BaseException:
            code, crash = None, traceback.format_exc()
    print(json.dumps({"index": job["index"], "code": code, "stdout": out.getvalue(), "stderr": err.getvalue(),
                      "crash": crash, "seconds": time.monotonic() - started}, ensure_ascii=True), flush=True)
"""


def run_campaign(jobs: list[dict]) -> list[dict]:
    """Each job's answer from the child; a job without an answer in CASE_DEADLINE_S is a hang
    (the child is killed and a new one takes the rest)."""
    answers, todo = [], list(jobs)
    while todo:
        child = subprocess.Popen([sys.executable, "-c", CHILD], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                 text=True, env={**os.environ, "PYTHONIOENCODING": "utf-8:backslashreplace"})
        for job in todo:
            child.stdin.write(json.dumps(job) + "\n")
        child.stdin.close()
        selector = selectors.DefaultSelector()
        selector.register(child.stdout, selectors.EVENT_READ)
        try:
            while todo:
                if not selector.select(CASE_DEADLINE_S):
                    answers.append({"index": todo[0]["index"], "hang": True})
                    todo.pop(0)
                    break
                line = child.stdout.readline()
                if not line:
                    answers.append({"index": todo[0]["index"], "died": child.wait()})
                    todo.pop(0)
                    break
                answer = json.loads(line)
                assert answer["index"] == todo[0]["index"]
                answers.append(answer)
                todo.pop(0)
        finally:
            child.kill()
            child.wait()
    return answers


def judge(job: dict, answer: dict) -> str | None:
    """What is wrong with one answer, or None."""
    if answer.get("hang"):
        return f"no answer in {CASE_DEADLINE_S:g} s (a hang)"
    if "died" in answer:
        return f"the child process died ({answer['died']})"
    text = answer["stdout"] + answer["stderr"]
    if answer["crash"] or "Traceback" in text:
        return f"traceback: {(answer['crash'] or text).strip().splitlines()[-1]}"
    if answer["code"] == 0:
        return None if "checked, nothing run" in answer["stdout"] else f"exit 0 without the check line: {text!r:.200}"
    lines = answer["stderr"].strip().splitlines()
    if answer["code"] != 2 or len(lines) != 1:
        return f"exit {answer['code']} with {len(lines)} lines: {answer['stderr']!r:.300}"
    line = lines[0]
    named = f"ship-gnc sweep: {job['path']}: key '" in line or line.startswith(("ship-gnc sweep: --dask: key '",
                                                                                "ship-gnc sweep: --workers: key '",
                                                                                "ship-gnc sweep: --graph: key '"))
    if "--workers" in job["options"] and "argument --workers" in line:  # argparse's own usage line
        named = True
    if not named:
        return f"the refusal does not name the file and a key: {line!r:.300}"
    if not ACCEPTED.search(line.split("': ", 1)[-1]):
        return f"the refusal does not say what is accepted: {line!r:.300}"
    return None


def test_hostile_studies_are_refused_cleanly_or_accepted(tmp_path):
    seed = int(os.environ.get("SWEEP_FUZZ_SEED", random.SystemRandom().randrange(2**32)))
    print(f"\nSWEEP_FUZZ_SEED={seed}")
    jobs = campaign(seed, STUDIES, tmp_path)
    answers = run_campaign(jobs)
    assert [a["index"] for a in answers] == [j["index"] for j in jobs]
    wrong = [f"study {j['index']} ({j['what']}, options {j['options']}): {problem}"
             for j, a in zip(jobs, answers) if (problem := judge(j, a)) is not None]
    refused = sum(a.get("code") == 2 for a in answers)
    print(f"{len(jobs)} hostile studies: {refused} refused, {sum(a.get('code') == 0 for a in answers)} accepted, "
          f"{len(wrong)} wrong; slowest {max(a.get('seconds', 0.0) for a in answers):.2f} s")
    assert not wrong, f"seed {seed}:\n" + "\n".join(wrong[:20])
    assert refused >= 0.6 * len(jobs)  # the generator is hostile: most must be refused
    # nothing was written by the checks: no output directory made
    assert not (tmp_path / "out").exists()


def test_the_installed_command_on_a_few_hostile_studies(tmp_path):
    from ship_gnc_bringup.harness import executable_path

    jobs = campaign(20260101, 6, tmp_path)
    for job in jobs:
        done = subprocess.run([str(executable_path("ship_gnc_bringup", "ship-gnc")), "sweep", job["path"], "--check",
                               "--out", job["out"], *job["options"]], capture_output=True, text=True, timeout=120,
                              errors="backslashreplace")
        answer = {"code": done.returncode, "stdout": done.stdout, "stderr": done.stderr, "crash": ""}
        problem = judge(job, answer)
        assert problem is None, (job["what"], problem)
