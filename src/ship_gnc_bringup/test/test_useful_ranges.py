"""Parameters whose accepted range let a value silently disable or cripple a node (issue 18,
item 4: "ranges are physical, not the float range").  Each value below was accepted before and
was found to hang a run, answer every step with the fallback, switch a safety check off or
make the judge's ``docked`` meaningless (docs/safety.md, section 4); each is now refused by
``check_run_inputs`` in one line naming the key, and the bound itself is accepted.  Pure: the
check plans the short open-water scenario, no node starts."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from ship_gnc_common.errors import ConfigError

REPO = Path(__file__).resolve().parents[3]


def scenario_file(tmp_path: Path, **sections) -> Path:
    doc = yaml.safe_load((REPO / "config" / "scenarios" / "open_water_step.yaml").read_text())
    body = doc["scenario"]
    body["map"] = str(REPO / "config" / "maps" / Path(body["map"]).name)
    body.update(sections)
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


CRIPPLING = [  # (section, values, the key named, what the value did before)
    ("mpc", {"daqp.iter_limit": 1}, "scenario.mpc.daqp.iter_limit", "every step the fallback"),
    ("mpc", {"osqp.max_iter": 24}, "scenario.mpc.osqp.max_iter", "below OSQP's check interval: never solved"),
    ("mpc", {"osqp.eps_abs": 1.0}, "scenario.mpc.osqp.eps_abs", "'solved' at any answer"),
    ("mpc", {"daqp.primal_tol": 0.5}, "scenario.mpc.daqp.primal_tol", "rows violated by half a unit"),
    ("mpc", {"state_max_age_s": 1000.0}, "mpc.state_max_age_s", "the stale-state check off"),
    ("mpc", {"constraints.corridor_max_age_s": 1.0e5}, "mpc.constraints.corridor_max_age_s", "stale corridors"),
    ("mpc", {"stamp_future_tolerance_s": 1.0e5}, "mpc.stamp_future_tolerance_s", "future stamps accepted"),
    ("plant", {"command_timeout_s": 1.0e5}, "plant.command_timeout_s", "a lost command held for a day"),
    ("navigation", {"estimator.integration_dt_s": 1e-7}, "navigation.estimator.integration_dt_s", "hung > 5 min"),
    ("plant", {"integration_dt_s": 1e-4}, "plant.integration_dt_s", "10^5 RK4 steps per step"),
    ("guidance", {"docked.position_m": 1.0e5}, "scenario.guidance.docked.position_m", "'docked' 50 m off"),
    ("guidance", {"docked.heading_deg": 10.0}, "scenario.guidance.docked.heading_deg", "bow beside the berth"),
    ("guidance", {"docked.speed_mps": 1.0}, "scenario.guidance.docked.speed_mps", "docked at 1 m/s"),
    ("guidance", {"speed.cruise_mps": 1e-6}, "scenario.guidance.speed.cruise_mps", "limits the MPC refuses"),
    ("guidance", {"trajectory.step_s": 1e-3}, "scenario.guidance.trajectory.step_s", "10^5+ poses a step"),
    ("guidance", {"speed.grid_m": 1e-4}, "scenario.guidance.speed.grid_m", "700,000 points, 8x slower"),
    ("guidance", {"diagnostics_period_s": 1e-4}, "scenario.guidance.diagnostics_period_s", "a busy timer"),
    ("mpc", {"thrust_need.min_samples": 1000}, "scenario.mpc.thrust_need.min_samples", "the abort check off"),
    ("mpc", {"input_rate_max_per_s": [1e-9, 1e-9, 1e-9]}, "scenario.mpc.input_rate_max_per_s", "DARE traceback"),
    ("mpc", {"scaled.position_per_m": 0.0, "scaled.heading_per_deg": 0.0}, "scenario.mpc.scaled.position_per_m",
     "DARE traceback"),
    ("mpc", {"vessel": "supply_vessel"}, "scenario.mpc.vessel", "another ship's model: collision"),
]


@pytest.mark.parametrize(("section", "values", "key", "before"), CRIPPLING, ids=[c[2] for c in CRIPPLING])
def test_a_value_that_cripples_a_node_is_refused_at_the_check(tmp_path, section, values, key, before):
    from ship_gnc_run.stack import check_run_inputs

    with pytest.raises(ConfigError) as info:
        check_run_inputs(scenario_file(tmp_path, **{section: values}))
    named = {key} if len(values) == 1 else {key.rsplit(".", 2)[0] + "." + name for name in values}
    assert info.value.key in named, f"{before}: {info.value}"
    assert "\n" not in str(info.value) and "scenario.yaml" in info.value.source


def test_every_bound_itself_is_accepted(tmp_path):
    """The edges of the new ranges all at once (the ferry: 180 m x 28 m, Ts = 10 s)."""
    from ship_gnc_common.stack_config import node_defaults
    from ship_gnc_run.stack import MAX_AGE_STEPS, check_run_inputs
    from ship_mpc.settings import horizon_steps

    n = horizon_steps(node_defaults("mpc"))
    ages_s = MAX_AGE_STEPS * 10.0
    params = check_run_inputs(scenario_file(
        tmp_path,
        mpc={"daqp.iter_limit": 3 * n, "state_max_age_s": ages_s, "constraints.corridor_max_age_s": ages_s,
             "stamp_future_tolerance_s": ages_s, "thrust_need.min_samples": 100, "osqp.max_iter": 1000,
             "osqp.eps_abs": 1e-3, "daqp.primal_tol": 1e-3},
        navigation={"estimator.integration_dt_s": 1e-3},
        plant={"command_timeout_s": ages_s, "integration_dt_s": 1e-3},
        guidance={"docked.position_m": 14.0, "docked.heading_deg": 8.9, "docked.speed_mps": 0.5,
                  "speed.cruise_mps": 0.01, "diagnostics_period_s": 0.01}))
    assert params.mpc["daqp.iter_limit"] == 3 * n and params.mission.settings.docking.position_m == 14.0


def test_a_short_control_step_keeps_the_default_ages(tmp_path):
    """The age bound is the larger of ten control steps and 100 s: at Ts = 1 s the defaults
    (30 s) stand, 101 s does not."""
    from ship_gnc_run.stack import check_run_inputs

    short = {"plant": {"step_period_s": 1.0, "integration_dt_s": 0.1}, "mpc": {"sample_time_s": 1.0}}
    check_run_inputs(scenario_file(tmp_path, **short))
    with pytest.raises(ConfigError) as info:
        check_run_inputs(scenario_file(tmp_path, plant=short["plant"], mpc={"sample_time_s": 1.0,
                                                                            "state_max_age_s": 101.0}))
    assert info.value.key == "mpc.state_max_age_s", str(info.value)
