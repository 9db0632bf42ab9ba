from setuptools import find_packages, setup

package_name = "himos_sim"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/launch", ["launch/himos_mission.launch.py"]),
        # The RViz2 config and the Foxglove layout (himos_sim/views.py, docs/views.md)
        ("share/" + package_name + "/config", ["config/himos.rviz", "config/himos.foxglove.json"]),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="HIMoS developers",
    maintainer_email="himos@example.org",
    description="HIMoS simulator: seabed world, ground-truth sensing and scoring, the simulator node, the batch runner and experiments",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "himos = himos_sim.cli:main",
            "himos_sim_node = himos_sim.nodes.sim_node:main",
            "himos_fleet_sim_node = himos_sim.nodes.fleet_sim_node:main",
            "himos_channel = himos_sim.nodes.channel_node:main",
        ],
    },
)
