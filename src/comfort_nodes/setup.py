"""ament_python package comfort_nodes: the comfort core, nodes and offline tools."""

from glob import glob

from setuptools import Extension, find_packages, setup

PACKAGE = "comfort_nodes"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "tests"]),
    package_data={PACKAGE: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
    ],
    install_requires=["setuptools"],
    # C kernels (record scan, running RMS, Welch steps), loaded with ctypes by comfort_nodes/native.py;
    # no floating-point contraction, so every operation is the IEEE one the source writes
    ext_modules=[Extension(f"{PACKAGE}._native", [f"{PACKAGE}/_native.c"], extra_compile_args=["-O3", "-ffp-contract=off"])],
    zip_safe=False,
    maintainer="Ride comfort team",
    maintainer_email="ride-comfort@example.org",
    description="EN 12299 / ISO 2631 ride-comfort monitoring for railway vehicles",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            # ROS nodes (ros2 run comfort_nodes <name>)
            "monitor_node = comfort_nodes.nodes.monitor_node:main",
            "recorder_node = comfort_nodes.nodes.recorder_node:main",
            "player_node = comfort_nodes.nodes.player_node:main",
            # command-line tools
            "comfort-suite = comfort_nodes.launcher:main",
            "comfort-metrics = comfort_nodes.cli.metrics:main",
            "comfort-analyze = comfort_nodes.cli.analyze:main",
            "comfort-gap = comfort_nodes.cli.gap:main",
            "comfort-demo = comfort_nodes.cli.demo:main",
        ],
    },
)
