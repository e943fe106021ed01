"""ament_python package: `colcon build` installs lib/search_planner/<exe>; `pip install .` works too."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "search_planner"

# The one place where Python dependency ranges are pinned.
INSTALL_REQUIRES = [
    "numpy>=1.24,<3",
    "pyyaml>=6.0,<7",
    "matplotlib>=3.6,<4",
    "rosbags>=0.11,<0.12",
    "pydantic>=2.6,<3",
    "rasterio>=1.3,<2",
    "pyproj>=3.5,<4",
    "tqdm>=4.64,<5",
    "numba>=0.61,<1",  # the lane optimiser's (max, +) kernel (docs/scaling.md)
]
# "cluster": running studies on a Dask cluster (docs/cluster.md); the tests start a real one.
CLUSTER = ["dask[distributed]>=2024.1,<2028"]
EXTRAS = {
    "cluster": CLUSTER,
    "test": ["pytest>=7.4,<9", "hypothesis>=6.80,<7", "jsonschema>=4.18,<5", "ruff>=0.4",
             "colcon-common-extensions>=0.3", *CLUSTER],
    "bench": ["scipy>=1.10,<2"],
}

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*", "benchmarks"]),
    package_data={PACKAGE: ["scenarios/*.yaml", "scenarios/*.json", "scenarios/*.tif"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/scenarios", glob(f"{PACKAGE}/scenarios/*.yaml") + glob(f"{PACKAGE}/scenarios/*.json")
         + glob(f"{PACKAGE}/scenarios/*.tif")),
        (f"share/{PACKAGE}/config", glob("config/*")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
    ],
    install_requires=INSTALL_REQUIRES,
    extras_require=EXTRAS,
    python_requires=">=3.10",
    zip_safe=True,
    maintainer="search_planner developers",
    maintainer_email="search-planner@example.com",
    description="Environment-aware search and characterization planning for AUVs (ROS 2).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            # each imports its program after taking over the stop signals (search_planner/executables.py)
            "search-planner = search_planner.executables:command_line",
            "belief_server = search_planner.executables:belief_server",
            "characterization_planner = search_planner.executables:characterization_planner",
            "search_planner = search_planner.executables:search_planner",
            "simulated_sensor = search_planner.executables:simulated_sensor",
            "bringup = search_planner.executables:bringup",
        ],
    },
)
