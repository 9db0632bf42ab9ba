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
    description="HIMoS belief, global and local planners, baselines, batch runner and nodes",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "himos = himos_planning.cli:main",
        ],
    },
)
