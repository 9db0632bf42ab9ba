from setuptools import find_packages, setup

package_name = "himos_core"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    # maps/<name>/* is the compact suite, maps/paper/<name>/* and maps/tuning/<name>/* the others
    package_data={package_name: ["config/*.yaml", "maps/*/*", "maps/paper/*/*", "maps/tuning/*/*"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", ["himos_core/config/himos_params.yaml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="HIMoS developers",
    maintainer_email="himos@example.org",
    description="HIMoS core: parameters, grid and maps, vehicle, sensor models, observations, planner API, ROS helpers",
    license="Apache-2.0",
)
