"""ament_python package ship_mpc."""

from setuptools import find_packages, setup

PACKAGE = "ship_mpc"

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
    description="Linear MPC with integral action (thesis 3.3) as a ROS 2 node.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["mpc_node = ship_mpc.mpc_node:main"]},
)
