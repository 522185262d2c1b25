from setuptools import find_packages, setup

PACKAGE = "ev_climate_bag"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="EV climate maintainers",
    maintainer_email="dev@example.com",
    description="rosbag2-layout MCAP writer/reader, recovery, recorder node and replay.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "recorder = ev_climate_bag.recorder_node:main",
            "replay = ev_climate_bag.replay:main",
            "recover_bag = ev_climate_bag.recover_bag:main",
        ]
    },
)
