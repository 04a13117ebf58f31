"""ament_python package track_sim: track, wheel and vehicle-dynamics simulator."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "track_sim"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "tests"]),
    package_data={PACKAGE: ["py.typed", "fastdds_profiles.xml", "presets/*.yaml", "scenarios/*.yaml", "routes/*.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Ride comfort team",
    maintainer_email="ride-comfort@example.org",
    description="Railway track, wheel and vehicle-dynamics simulator producing IMU signals",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "sim_node = track_sim.nodes.sim_node:main",
            "track-sim = track_sim.cli:main",
        ],
    },
)
