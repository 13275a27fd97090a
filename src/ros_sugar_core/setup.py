from setuptools import find_packages, setup

package_name = "ros_sugar_core"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={"ros_sugar": ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools", "attrs", "numpy"],
    zip_safe=True,
    maintainer="Sugar developers",
    maintainer_email="sugar-dev@example.com",
    description="Sugar core: topics, conditions, events, actions, fallbacks, BaseComponent.",
    license="MIT",
    extras_require={"test": ["pytest"]},
)
