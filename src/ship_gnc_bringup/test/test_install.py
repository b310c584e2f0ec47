"""The install is what ros2cli expects: executables in <prefix>/lib/<pkg>/, ament index markers."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from ament_index_python.packages import get_package_prefix, get_package_share_directory, get_packages_with_prefixes

from gnc_testkit import REPO

EXECUTABLES = {"ship_plant": ["plant_node", "step_experiment"], "ship_navigation": ["navigation_node"],
               "ship_mpc": ["mpc_node"], "ship_guidance": ["guidance_node"],
               "ship_gnc_bag": ["recorder_node"], "ship_gnc_sim": ["docking_study", "mpc_experiments"],
               "ship_gnc_bringup": ["ship-gnc", "launch_parameters", "mission_supervisor", "live_view_node"]}
PACKAGES = sorted(p.parent.name for p in (REPO / "src").glob("*/package.xml"))

# Every third-party import of the packages, in one table: import name -> (the PyPI
# distribution requirements.txt pins, the key package.xml declares).  Keys are those a
# Jazzy user's rosdep resolves: the Debian/Ubuntu package where one exists, otherwise the
# rosdep convention for a PyPI-only module, python3-<distribution>-pip.
THIRD_PARTY = {
    "numpy": ("numpy", "python3-numpy"),
    "scipy": ("scipy", "python3-scipy"),
    "yaml": ("PyYAML", "python3-yaml"),
    "shapely": ("shapely", "python3-shapely"),
    "matplotlib": ("matplotlib", "python3-matplotlib"),
    "pydantic": ("pydantic", "python3-pydantic"),
    "dask": ("dask", "python3-dask"),
    "distributed": ("distributed", "python3-distributed"),
    "psutil": ("psutil", "python3-psutil"),
    "threadpoolctl": ("threadpoolctl", "python3-threadpoolctl"),
    "pandas": ("pandas", "python3-pandas"),
    "numba": ("numba", "python3-numba"),
    "daqp": ("daqp", "python3-daqp-pip"),
    "osqp": ("osqp", "python3-osqp-pip"),
    "quadprog": ("quadprog", "python3-quadprog-pip"),
    "mcap": ("mcap", "python3-mcap-pip"),
    "mcap_ros2": ("mcap-ros2-support", "python3-mcap-ros2-support-pip"),
    "foxglove": ("foxglove-sdk", "python3-foxglove-sdk-pip"),
    "domain_coordinator": ("ros-domain-coordinator", "domain_coordinator"),
}
# the pinned requirements: to run (make demo), to test (make test), to benchmark (make bench)
REQUIREMENTS = ("requirements.txt", "requirements-dev.txt", "requirements-bench.txt")
# ROS packages the launch files import; they come with ros2launch, not with this venv
ROS_TOOL_PACKAGES = {"launch", "launch_ros"}


def test_every_package_is_in_the_ament_index_of_the_venv():
    index = get_packages_with_prefixes()
    for pkg in PACKAGES:
        assert Path(index[pkg]).resolve() == Path(sys.prefix).resolve(), pkg
        assert (Path(get_package_share_directory(pkg)) / "package.xml").is_file()


@pytest.mark.graph
@pytest.mark.parametrize(("pkg", "exe"), [(p, e) for p, es in EXECUTABLES.items() for e in es])
def test_executables_are_where_ros2_run_looks(pkg, exe):
    path = Path(get_package_prefix(pkg)) / "lib" / pkg / exe
    assert path.is_file() and os.access(path, os.X_OK)
    if exe == "step_experiment":
        out = subprocess.run([str(path), "--help"], capture_output=True, text=True, timeout=60)
        assert out.returncode == 0 and "--vessel" in out.stdout


def test_installed_config_is_the_repository_config():
    installed = Path(get_package_share_directory("ship_gnc_common")) / "config"
    for path in (REPO / "config").rglob("*.yaml"):
        assert (installed / path.relative_to(REPO / "config")).read_text() == path.read_text(), path


@pytest.mark.graph
def test_colcon_builds_the_workspace(tmp_path):
    """A plain `colcon build` (isolated layout, as on a Jazzy machine) installs lib/<pkg>/<exe>."""
    colcon = Path(sys.prefix) / "bin" / "colcon"
    work = tmp_path / "ws"
    shutil.copytree(REPO / "src", work / "src")
    shutil.copytree(REPO / "config", work / "config")
    result = subprocess.run([str(colcon), "--log-base", str(work / "log"), "build", "--base-paths", "src",
                             "--build-base", str(work / "build"), "--install-base", str(work / "install")],
                            cwd=work, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    for pkg, exes in EXECUTABLES.items():
        for exe in exes:
            assert os.access(work / "install" / pkg / "lib" / pkg / exe, os.X_OK)
    for pkg in PACKAGES:
        assert (work / "install" / pkg / "share" / "ament_index" / "resource_index" / "packages" / pkg).is_file()
    assert (work / "install" / "ship_gnc_common" / "share" / "ship_gnc_common" / "config" / "ship_gnc.yaml").is_file()


def test_package_xml_is_format_3_with_exec_depends():
    import xml.etree.ElementTree as ET

    for pkg in PACKAGES:
        root = ET.parse(REPO / "src" / pkg / "package.xml").getroot()
        assert root.get("format") == "3" and root.findtext("name") == pkg
        assert root.findall("exec_depend"), pkg
        assert root.find("export/build_type").text == "ament_python"


def _imports(path: Path) -> set[str]:
    """Top-level names of every absolute import in ``path`` (lazy ones inside functions too)."""
    import ast

    names = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def _manifest_key(name: str, ros_packages: set[str]) -> str | None:
    """What package.xml must declare for ``import name`` (None: the standard library)."""
    if name in sys.stdlib_module_names or name == "__future__":
        return None
    if name in THIRD_PARTY:
        return THIRD_PARTY[name][1]
    if name in ros_packages or name in ROS_TOOL_PACKAGES or name in PACKAGES:
        return name
    raise AssertionError(f"import {name!r}: not in THIRD_PARTY, not a ROS package; add it to the table")


@pytest.mark.parametrize("pkg", PACKAGES)
def test_every_import_is_declared_in_package_xml(pkg):
    import xml.etree.ElementTree as ET

    ros_packages = set(get_packages_with_prefixes())
    root = REPO / "src" / pkg
    declared = {e.text for e in ET.parse(root / "package.xml").getroot().findall("exec_depend")}
    sources = sorted((root / pkg).rglob("*.py")) + sorted((root / "launch").glob("*.py"))
    missing = {}
    for source in sources:
        for name in _imports(source):
            key = _manifest_key(name, ros_packages)
            if key is not None and key != pkg and key not in declared:
                missing.setdefault(key, source.relative_to(REPO).as_posix())
    assert not missing, f"{pkg}/package.xml lacks exec_depend for {missing}"
    known = {key for _, key in THIRD_PARTY.values()} | ros_packages | ROS_TOOL_PACKAGES | set(PACKAGES)
    assert declared <= known, f"{pkg}/package.xml declares unknown keys {sorted(declared - known)}"


def test_every_third_party_module_is_pinned_in_requirements():
    pinned = {line.split("==")[0].strip().lower() for name in REQUIREMENTS
              for line in (REPO / name).read_text().splitlines() if "==" in line and not line.lstrip().startswith("#")}
    for module, (distribution, _) in THIRD_PARTY.items():
        assert distribution.lower() in pinned, f"{module}: {distribution} is not pinned in {REQUIREMENTS}"


def test_the_import_scan_sees_lazy_and_from_imports(tmp_path):
    source = tmp_path / "m.py"
    source.write_text("import os.path\nfrom mcap.reader import make_reader\nfrom . import sibling\n"
                      "def f():\n    import daqp\n")
    assert _imports(source) == {"os", "mcap", "daqp"}
    assert _manifest_key("os", set()) is None and _manifest_key("daqp", set()) == "python3-daqp-pip"
    with pytest.raises(AssertionError, match="add it to the table"):
        _manifest_key("left_pad", set())


@pytest.mark.graph
def test_ship_gnc_is_on_the_venv_path_and_where_ros2_run_looks():
    on_path = Path(sys.prefix) / "bin" / "ship-gnc"
    for exe in (on_path, Path(get_package_prefix("ship_gnc_bringup")) / "lib" / "ship_gnc_bringup" / "ship-gnc"):
        out = subprocess.run([str(exe), "run", "--help"], capture_output=True, text=True, timeout=60)
        assert out.returncode == 0 and "--domain-id" in out.stdout, exe
    found = shutil.which("ship-gnc", path=str(Path(sys.prefix) / "bin"))
    assert found and Path(found).resolve() == (Path(sys.prefix) / "lib" / "ship_gnc_bringup" / "ship-gnc").resolve()


def test_the_launch_file_is_installed():
    for name in ("docking.launch.py", "mission_end.py"):
        launch = Path(get_package_share_directory("ship_gnc_bringup")) / "launch" / name
        assert launch.read_text() == (REPO / "src" / "ship_gnc_bringup" / "launch" / name).read_text()
