"""`HotLogger`: a node's rcutils logger for lines logged per message or per firing.

rclpy's ``RcutilsLogger.log`` identifies its caller (for its ``once``/``throttle`` filters) with
``inspect.getframeinfo`` and ``os.path.realpath`` on every call: about 0.2 ms a line here, where
the line itself costs 5 us. `HotLogger` sends the same message, severity and logger name to the
same rcutils function (console, ``/rosout`` and the log file alike), with its caller's function,
file and line read from the frame directly. No filters (``once``, ``throttle``): use the node's
logger for those.
"""

# mypy: disallow-untyped-calls=False

from __future__ import annotations

import sys
from typing import Any

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.impl.logging_severity import LoggingSeverity

__all__ = ["HotLogger"]


class HotLogger:
    """``HotLogger(node.get_logger())``: ``.info(msg)``, ``.warning(msg)``, ``.error(msg)``."""

    def __init__(self, logger: Any) -> None:
        self.name = str(logger.name)

    def _log(self, severity: LoggingSeverity, message: str) -> None:
        if not _rclpy.rclpy_logging_logger_is_enabled_for(self.name, severity):
            return
        caller = sys._getframe(2)
        _rclpy.rclpy_logging_rcutils_log(severity, self.name, message, caller.f_code.co_name,
                                         caller.f_code.co_filename, caller.f_lineno)

    def debug(self, message: str) -> None:
        self._log(LoggingSeverity.DEBUG, message)

    def info(self, message: str) -> None:
        self._log(LoggingSeverity.INFO, message)

    def warning(self, message: str) -> None:
        self._log(LoggingSeverity.WARN, message)

    def error(self, message: str) -> None:
        self._log(LoggingSeverity.ERROR, message)
