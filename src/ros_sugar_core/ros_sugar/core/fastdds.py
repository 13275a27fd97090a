"""Fast DDS settings a Sugar process needs: no intra-process delivery between the participants of one process.

Every rclpy Context is a DDS participant of its own; the threaded Launcher runs one per component, the
Monitor and itself in one process, and a test session makes one per test. With Fast DDS's intra-process
delivery (its default), a writer hands a sample to a reader of another participant of the same process
on the writer's own thread, with the writer's lock held; discovery does the same with its built-in
endpoints. That takes the locks in the order endpoint -> PDP, against the order domain -> PDP -> endpoint
taken everywhere else (eProsima's own account: Fast-DDS issue 1016), so creating an entity while another
participant of the process is discovering can deadlock. Caught here (gdb, Fast DDS 2.14, issue 17's
"livelock"): the main thread, holding the GIL, in ``rcl_service_init`` -> ``create_datareader`` ->
``StatefulWriter::intraprocess_delivery`` -> ``EDPSimpleSUBListener::onNewCacheChangeAdded`` waiting for a
mutex, while a receive thread in ``PDPListener`` -> ``StatefulWriter::matched_reader_add`` waits for the
writer's; every other Python thread then waits for the GIL for ever.

With intra-process delivery off, participants of one process talk through the shared-memory transport
like participants of two processes: no cross-participant call on the writer's thread, so no inversion.
Fast DDS reads its profile file once, when the process makes its first participant: call
`disable_intraprocess_delivery` before that (the Launcher does when it is made, the test fixtures at the
start of the session). A profile file the user set (FASTDDS_/FASTRTPS_DEFAULT_PROFILES_FILE) is left alone.
"""

from __future__ import annotations

import logging
import os
import tempfile
from pathlib import Path

_log = logging.getLogger(__name__)

PROFILE_ENV = ("FASTDDS_DEFAULT_PROFILES_FILE", "FASTRTPS_DEFAULT_PROFILES_FILE")  # Fast DDS 3.x, 2.x names

PROFILE_XML = """<?xml version="1.0" encoding="UTF-8" ?>
<!-- written by ros_sugar.core.fastdds: no intra-process delivery between participants of one process -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <library_settings>
    <intraprocess_delivery>OFF</intraprocess_delivery>
  </library_settings>
</dds>
"""


def disable_intraprocess_delivery() -> Path | None:
    """Point Fast DDS at a profile with intra-process delivery off, unless a profile file is already set;
    the file used (None: the user's own is kept). Child processes inherit it through the environment."""
    for name in PROFILE_ENV:
        current = os.environ.get(name)
        if current and Path(current).name != "sugar_fastdds.xml":
            _log.info("Fast DDS profile %s=%s kept: intra-process delivery is as it says", name, current)
            return None
    path = Path(tempfile.gettempdir()) / f"sugar-{os.getuid()}" / "sugar_fastdds.xml"
    if not path.exists() or path.read_text() != PROFILE_XML:
        path.parent.mkdir(parents=True, exist_ok=True)
        partial = path.with_suffix(f".{os.getpid()}.tmp")
        partial.write_text(PROFILE_XML)
        partial.replace(path)  # atomic: another process reading it sees all of it or the old one
    for name in PROFILE_ENV:
        os.environ[name] = str(path)
    return path
