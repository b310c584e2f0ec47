"""Who may import the model: it sits below the blocks and imports none of them; the estimator
(ship_navigation) takes its process model from it, not from the plant (ship_plant)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2]
BLOCKS = ("ship_plant", "ship_navigation", "ship_mpc", "ship_guidance", "ship_gnc_bringup")


def imported_packages(package: str) -> dict[str, str]:
    """First-party top-level names every module of ``package`` imports -> one module that does."""
    found = {}
    for path in sorted((SRC / package / package).rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module] if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module else [])
            for name in names:
                top = name.split(".")[0]
                if top.startswith("ship_") and top != package:
                    found.setdefault(top, path.name)
    return found


def test_the_model_imports_only_the_common_package():
    assert set(imported_packages("ship_gnc_model")) <= {"ship_gnc_common"}


@pytest.mark.parametrize("block", ["ship_navigation", "ship_mpc", "ship_guidance"])
def test_the_estimator_mpc_and_guidance_do_not_import_the_plant(block):
    assert "ship_plant" not in imported_packages(block)
    assert "ship_gnc_model" in imported_packages(block)


def test_no_block_reaches_for_the_old_copies():
    """The model's old homes are gone: nothing imports them."""
    gone = ("ship_plant.model", "ship_plant.fused_rk4", "ship_gnc_common.vessel", "ship_gnc_bringup.hull")
    for package in BLOCKS:
        for path in (SRC / package / package).rglob("*.py"):
            text = path.read_text()
            assert not any(f"import {g}" in text or f"from {g} " in text for g in gone), path
