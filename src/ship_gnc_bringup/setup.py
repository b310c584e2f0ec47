"""ament_python package ship_gnc_bringup."""

from setuptools import find_packages, setup

PACKAGE = "ship_gnc_bringup"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/launch", ["launch/docking.launch.py", "launch/mission_end.py"]),
    ],
    install_requires=["setuptools"],
    extras_require={"test": ["pytest"]},  # colcon test runs pytest in the package (tests in test/)
    zip_safe=True,
    maintainer="ship-gnc maintainers",
    maintainer_email="maintainers@users.noreply.shipgnc.example",
    description="The ship-gnc command, the multi-process harness, the run monitor and the launch file.",
    license="Apache-2.0",
    entry_points={"console_scripts": [
        "launch_parameters = ship_gnc_bringup.launch_graph:main",
        "live_view_node = ship_gnc_bringup.live_view:main",
        "mission_supervisor = ship_gnc_bringup.mission_supervisor:main",
        "ship-gnc = ship_gnc_bringup.cli:main",
    ]},
)
