"""Test helpers shared by every Sugar package: ROS isolation, spinning, deadline waits.

Use from a package's ``test/conftest.py`` with ``from ros_sugar.testing.fixtures import *``.
Child processes are product code (`ros_sugar_monitor.processes`); their fixture is
``from ros_sugar_monitor.testing import *``.
"""

from .services import ServiceCaller, call_service
from .spinning import Recorder, Spinning
from .waiting import wait_for

__all__ = ["Recorder", "ServiceCaller", "Spinning", "call_service", "wait_for"]
