"""Packaging for gear_rig_sim: installable by colcon (ament_python) and by plain pip."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "gear_rig_sim"

setup(
    name=PACKAGE,
    version="0.1.0",
    description="Virtual spur gear test rig for ROS 2 (numba Newmark model, MCAP, Rerun)",
    license="Apache-2.0",
    # rerun-sdk 0.41 needs 3.11; the ROS 2 Jazzy wheels and numba 0.68 stop at 3.13
    # (scripts/test-pythons.sh tests each).
    python_requires=">=3.11, <3.14",
    packages=find_packages(exclude=["test", "test.*", "bench"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/config/scenarios", glob("config/scenarios/*.yaml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
    ],
    install_requires=[
        "numpy>=1.24",
        "numba>=0.59",
        "PyYAML>=6",
        "rosbags>=0.10",
        "mcap>=1.2",
        "zstandard>=0.22",  # the MCAP chunks (recording/mcapfile.py)
    ],
    extras_require={
        "dds": ["cyclonedds>=0.10.5"],
        "viewer": ["rerun-sdk>=0.41"],
        "plots": ["matplotlib>=3.7"],
        # mcap-ros2-support: the tests read recordings back with an independent ROS 2 decoder;
        # moto's S3 with flask (its server) and s3fs: a sweep to an S3-compatible server on
        # 127.0.0.1 (moto[server] would add every AWS service's parsers: cfn-lint, sympy, ...);
        "test": [
            "pytest>=8", "pytest-xdist>=3.5",  # scripts/test.sh runs the suite on two workers
            "mypy>=1.10", "ruff>=0.17", "mcap-ros2-support>=0.5",
            "moto[s3]>=5", "flask", "flask-cors", "s3fs>=2024.1",
            "playwright>=1.40",  # drives Debian's Chromium in the web viewer test (test_viewer_web.py)
            "colcon-common-extensions>=0.3",  # test_colcon.py builds and tests the package as a ROS user does
            "duckdb>=1.0",  # queries the exported Parquet as a user would (test_catalogue.py)
        ],
        # ROS 2 Jazzy from its Python wheels (CPython 3.10-3.13, manylinux x86_64): rclpy on
        # Fast DDS and the message packages the rig uses. colcon users get them from rosdep.
        "ros": [
            "ros-jazzy-rclpy",
            "ros-jazzy-common-interfaces",
            "ros-jazzy-rosgraph-msgs",
            "ros-jazzy-diagnostic-msgs",
            "ros-jazzy-rcl-interfaces",
            "ros-jazzy-rmw-fastrtps-cpp",
            "ros-jazzy-rmw-implementation",
            "ros-jazzy-ament-package",  # colcon's ament_python build (test_colcon.py)
        ],
        "dask": ["dask[distributed]>=2024.1", "fsspec>=2024.1"],
        # the sweep catalogue (pandas) and its Parquet and HDF5 export (recording/catalogue.py, tabular.py)
        "datasets": ["pandas>=2", "pyarrow>=15", "h5py>=3.10"],
    },
    zip_safe=True,
    entry_points={
        "console_scripts": [
            "gear-rig-sim = gear_rig_sim.cli.main:main",
            "gear_rig_node = gear_rig_sim.cli.node:node_main",
        ],
    },
)
