"""Values an attacker writes into a scenario or vessel file that are not floats or names at all: an
integer of 400 digits (YAML keeps it an ``int``; ``float()`` of it raises OverflowError) and a
matrix of the wrong type where the range check ran before the type check.  Found by the
seeded YAML attacks of docs/safety.md (OverflowError and numpy tracebacks); each is now one
ConfigError line naming the file and the key."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from ship_gnc_common.errors import ConfigError

REPO = Path(__file__).resolve().parents[3]
HUGE = 10**400


def _vessel(tmp_path: Path, edit) -> Path:
    doc = yaml.safe_load((REPO / "config" / "vessels" / "ropax_ferry.yaml").read_text())
    edit(doc["vessel"])
    path = tmp_path / "vessel.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.parametrize(("edit", "key"), [
    (lambda v: v["thrusters"]["max"].update(value=[HUGE, 1.0, 1.0]), "vessel.thrusters.max[0]"),
    (lambda v: v["length"].update(value=HUGE), "vessel.length"),
    (lambda v: v.update(mass_matrix_bis="not a matrix"), "vessel.mass_matrix_bis"),
    (lambda v: v.update(mass_matrix_bis=[[HUGE, 0, 0], [0, 1, 0], [0, 0, 1]]), "vessel.mass_matrix_bis[0][0]"),
    (lambda v: v.update(damping_matrix_bis=[[{"a": 1}, 0, 0], [0, 1, 0], [0, 0, 1]]),
     "vessel.damping_matrix_bis[0][0]"),
])
def test_a_vessel_number_beyond_floats_or_of_the_wrong_type_is_one_line(tmp_path, edit, key):
    from ship_gnc_model.vessel import load_vessel

    with pytest.raises(ConfigError) as info:
        load_vessel(_vessel(tmp_path, edit))
    assert info.value.key == key and "\n" not in str(info.value), str(info.value)


@pytest.mark.parametrize("name", ["horizon_steps", "sample_time_s", "daqp.iter_limit"])
def test_a_parameter_of_400_digits_is_refused_not_an_overflow(name):
    from ship_gnc_common.param_specs import check_spec
    from ship_gnc_common.stack_config import coerce, node_defaults

    with pytest.raises(ConfigError, match="float range|finite"):
        check_spec("mpc", name, HUGE, "scenario.yaml", f"scenario.mpc.{name}")
    default = node_defaults("mpc")[name]
    if isinstance(default, float):
        with pytest.raises(ConfigError):
            coerce(HUGE, default, "scenario.yaml", f"scenario.mpc.{name}")


def test_a_scenario_with_a_400_digit_integer_is_refused_at_load(tmp_path):
    from ship_guidance.scenario import load_scenario

    text = (REPO / "config" / "scenarios" / "open_water_step.yaml").read_text()
    text = text.replace("../maps/", str(REPO / "config" / "maps") + "/")
    path = tmp_path / "scenario.yaml"
    path.write_text(text.replace("limits: {time_s: 2000.0}", f"limits: {{time_s: {HUGE}}}") +
                    f"  mpc: {{horizon_steps: {HUGE}}}\n")
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert "\n" not in str(info.value) and info.value.key.startswith("scenario."), str(info.value)


@pytest.mark.parametrize("key", ["map", "vessel"])
@pytest.mark.parametrize("name", ["\ud800.geojson", "a\x00b.yaml"])
def test_a_file_name_no_system_can_take_is_one_line(tmp_path, key, name):
    """A lone surrogate or a NUL in the scenario's map or vessel name was a UnicodeEncodeError
    (or ValueError) traceback from pathlib."""
    from ship_guidance.scenario import load_scenario

    doc = yaml.safe_load((REPO / "config" / "scenarios" / "open_water_step.yaml").read_text())
    doc["scenario"]["map"] = str(REPO / "config" / "maps" / "open_water.geojson")
    doc["scenario"][key] = name
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(doc, allow_unicode=True), encoding="utf-8", errors="surrogatepass")
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert info.value.key == f"scenario.{key}" and "\n" not in str(info.value), str(info.value)


@pytest.mark.parametrize("text", ["vessel:\x00 {}", "a: b\x07", "\ufffe: 1"])
def test_yaml_text_with_characters_yaml_refuses_is_one_line(text):
    """A damaged bag's run-file text with a NUL made ``ship-gnc report`` end in a yaml
    ReaderError traceback (the reader refuses it as the loader is made, before the parse)."""
    from ship_gnc_common.safe_yaml import load_yaml_text

    with pytest.raises(ConfigError, match="not valid YAML"):
        load_yaml_text(text, "bag: vessel/v.yaml")
