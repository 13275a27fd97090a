from setuptools import find_packages, setup

package_name = "ros_sugar_examples"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Sugar developers",
    maintainer_email="sugar-dev@example.com",
    description="Runnable Sugar recipes.",
    license="MIT",
    extras_require={"test": ["pytest"]},
    entry_points={
        "console_scripts": [
            "demo = ros_sugar_examples.demo:main",
            "demo_threaded = ros_sugar_examples.demo_threaded:main",
            "tool_listing = ros_sugar_examples.tool_listing:main",
        ],
    },
)
