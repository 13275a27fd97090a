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
The same profile makes every participant send 20 discovery announcements 0.1 s apart when it starts
(Fast DDS's default is 5): measured in `make bench` (docs/benchmarks.md), a component's get_state answered
about 3 s after the component was up (its reply dropped: "failed to send response", the client's reply
reader not discovered yet, and the next announcement 3 s later); with 20, a one-component bring-up went from
3.8 s to 1.4-1.9 s and twenty from 18.9 s to 11.9 s on the same loaded machine.

Fast DDS reads its profile file once, when the process makes its first participant: call
`disable_intraprocess_delivery` before that (the Launcher does when it is made, the test fixtures at the
start of the session). A profile file the user set (FASTDDS_/FASTRTPS_DEFAULT_PROFILES_FILE) is left alone.
"""

from __future__ import annotations

import hashlib
import logging
import os
import tempfile
from pathlib import Path

_log = logging.getLogger(__name__)

PROFILE_ENV = ("FASTDDS_DEFAULT_PROFILES_FILE", "FASTRTPS_DEFAULT_PROFILES_FILE")  # Fast DDS 3.x, 2.x names

PROFILE_XML = """<?xml version="1.0" encoding="UTF-8" ?>
<!-- written by ros_sugar.core.fastdds: no intra-process delivery between participants of one process;
     20 initial discovery announcements 0.1 s apart (Fast DDS: 5), so that a participant that misses the first
     ones (a process still starting, a loaded machine) is found within 2 s, not at the next announcement 3 s on -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <library_settings>
    <intraprocess_delivery>OFF</intraprocess_delivery>
  </library_settings>
  <profiles>
    <participant profile_name="sugar_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <initialAnnouncements>
              <count>20</count>
              <period><nanosec>100000000</nanosec></period>
            </initialAnnouncements>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
"""


def disable_intraprocess_delivery() -> Path | None:
    """Point Fast DDS at a profile with intra-process delivery off, unless a profile file is already set;
    the file used (None: the user's own is kept). Child processes inherit it through the environment."""
    for name in PROFILE_ENV:
        current = os.environ.get(name)
        if current and not Path(current).name.startswith("sugar_fastdds"):
            _log.info("Fast DDS profile %s=%s kept: intra-process delivery is as it says", name, current)
            return None
    # named by its content: two Sugar versions on one machine (two checkouts) never rewrite each other's file
    digest = hashlib.sha256(PROFILE_XML.encode()).hexdigest()[:12]
    path = Path(tempfile.gettempdir()) / f"sugar-{os.getuid()}" / f"sugar_fastdds-{digest}.xml"
    if not path.exists() or path.read_text() != PROFILE_XML:
        path.parent.mkdir(parents=True, exist_ok=True)
        partial = path.with_suffix(f".{os.getpid()}.tmp")
        partial.write_text(PROFILE_XML)
        partial.replace(path)  # atomic: another process reading it sees all of it or the old one
    for name in PROFILE_ENV:
        os.environ[name] = str(path)
    return path
