"""ament_python package ship_gnc_model."""

from setuptools import find_packages, setup

PACKAGE = "ship_gnc_model"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="ship-gnc maintainers",
    maintainer_email="maintainers@users.noreply.shipgnc.example",
    description="The vessel model once: equations of motion, linearisations, hull geometry (no ROS).",
    license="Apache-2.0",
)
