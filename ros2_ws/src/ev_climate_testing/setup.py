from setuptools import find_packages, setup

PACKAGE = "ev_climate_testing"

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
    maintainer_email="maintainers@ev-climate.example.org",
    description="Helpers of the tests of every package (scenarios, recorded QPs, bags, executors, processes).",
    license="Apache-2.0",
)
