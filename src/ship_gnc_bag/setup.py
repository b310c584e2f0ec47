"""ament_python package ship_gnc_bag."""

from setuptools import find_packages, setup

PACKAGE = "ship_gnc_bag"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    extras_require={"test": ["pytest"]},
    zip_safe=True,
    maintainer="ship-gnc maintainers",
    maintainer_email="maintainers@users.noreply.shipgnc.example",
    description="Recorder node, bag reader, recovery, replay and report of ship-gnc runs.",
    license="Apache-2.0",
    entry_points={"console_scripts": [
        "recorder_node = ship_gnc_bag.recorder_node:main",
    ]},
)
