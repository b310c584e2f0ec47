"""ament_python package ship_plant."""

from setuptools import find_packages, setup

PACKAGE = "ship_plant"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    extras_require={"test": ["pytest"]},  # colcon test runs pytest in the package (tests in test/)
    zip_safe=True,
    maintainer="ship-gnc maintainers",
    maintainer_email="maintainers@users.noreply.shipgnc.example",
    description="3-DOF nonlinear ship plant simulator node.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "plant_node = ship_plant.plant_node:main",
            "step_experiment = ship_plant.step_experiment:main",
        ],
    },
)
