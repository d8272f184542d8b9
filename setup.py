"""ament_python package ris_twin (also pip-installable: `pip install -e .`)."""
from glob import glob
import os

from setuptools import find_packages, setup

PACKAGE = "ris_twin"


def tree(folder: str) -> list[tuple[str, list[str]]]:
    """data_files entries that keep the folder structure under share/ris_twin."""
    out = []
    for root, _dirs, files in os.walk(folder):
        paths = [os.path.join(root, f) for f in files if not f.endswith((".pyc",))]
        if paths:
            out.append((os.path.join("share", PACKAGE, root), paths))
    return out


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["tests", "tests.*"]),
    package_data={PACKAGE: ["py.typed", "data/*"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/launch", glob("launch/*.py")),
        *tree("msg_config"),
        *tree("bags"),
    ],
    # Runtime dependencies are pinned in requirements.txt (make venv); colcon builds must not reach
    # for PyPI, so only setuptools is declared here (see README, "In a real ROS 2 Jazzy workspace").
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="ris_twin developers",
    maintainer_email="ris-twin@example.org",
    description="Digital twin of rolling-type isolation systems for shake-table tests",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "ris-twin = ris_twin.cli:main",
            "table_source = ris_twin.nodes.table_source:main",
            "twin = ris_twin.nodes.twin:main",
            "recorder = ris_twin.nodes.recorder:main",
            "udp_source = ris_twin.nodes.udp_source:main",
            "viewer = ris_twin.nodes.viewer:main",
        ],
    },
)
