"""The install is what ros2cli expects: executables in <prefix>/lib/<pkg>/, ament index markers."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from ament_index_python.packages import get_package_prefix, get_package_share_directory, get_packages_with_prefixes

from conftest import REPO

EXECUTABLES = {"ship_plant": ["plant_node", "step_experiment"], "ship_navigation": ["navigation_node"],
               "ship_mpc": ["mpc_node"]}
PACKAGES = ["ship_gnc_common", "ship_plant", "ship_gnc_bringup", "ship_navigation", "ship_mpc"]


def test_every_package_is_in_the_ament_index_of_the_venv():
    index = get_packages_with_prefixes()
    for pkg in PACKAGES:
        assert Path(index[pkg]).resolve() == Path(sys.prefix).resolve(), pkg
        assert (Path(get_package_share_directory(pkg)) / "package.xml").is_file()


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
