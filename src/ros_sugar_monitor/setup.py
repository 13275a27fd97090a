from setuptools import find_packages, setup

package_name = "ros_sugar_monitor"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["py.typed", "web/static/*.html", "web/static/*.js", "web/static/*.css"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools", "attrs", "aiohttp"],
    zip_safe=True,
    maintainer="Sugar developers",
    maintainer_email="sugar-dev@example.com",
    description="Sugar Monitor node and Launcher.",
    license="MIT",
    extras_require={"test": ["pytest"]},
    entry_points={
        "console_scripts": [
            "monitor = ros_sugar_monitor.executables.monitor:main",
            "component = ros_sugar_monitor.executables.component:main",
            "sugar = ros_sugar_monitor.cli:main",
        ],
    },
)
