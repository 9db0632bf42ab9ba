from setuptools import find_packages, setup

package_name = "himos_planning"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="HIMoS developers",
    maintainer_email="himos@example.org",
    description="HIMoS belief, global and local planners, baselines, their nodes and the mission recorder",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "belief_mapper = himos_planning.nodes.belief_mapper_node:main",
            "global_planner = himos_planning.nodes.global_planner_node:main",
            "local_planner = himos_planning.nodes.local_planner_node:main",
            "himos_recorder = himos_planning.nodes.recorder_node:main",
        ],
    },
)
