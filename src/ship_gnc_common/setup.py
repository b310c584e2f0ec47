"""ament_python package ship_gnc_common; also installs the stack's config/ into its share."""

import os
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "ship_gnc_common"
HERE = Path(__file__).resolve().parent
CONFIG = HERE.parent.parent / "config"  # the repository's config/, the one source of defaults


def config_data_files() -> list[tuple[str, list[str]]]:
    """Every file under config/, installed to share/<pkg>/config/ keeping sub-folders."""
    groups: dict[str, list[str]] = {}
    for path in sorted(CONFIG.rglob("*")):
        if path.is_file():
            rel = path.parent.relative_to(CONFIG)
            dest = str(Path("share", PACKAGE, "config", rel))
            groups.setdefault(dest, []).append(os.path.relpath(path, HERE))
    return sorted(groups.items())


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        *config_data_files(),
    ],
    install_requires=["setuptools"],
    extras_require={"test": ["pytest"]},  # colcon test runs pytest in the package (tests in test/)
    zip_safe=True,
    maintainer="ship-gnc maintainers",
    maintainer_email="maintainers@users.noreply.shipgnc.example",
    description="Frames, units, vessel and config loading, message conversion for ship-gnc.",
    license="Apache-2.0",
)
