"""repac over Eclipse Zenoh: serve a robot controller as a cell, use it from elsewhere.

- :func:`connect` / :class:`RemoteCell`: a served cell with the task API of a local
  :class:`repac_core.app.Application` (``submit``, ``run``, ``run_mission``, ``hold``...);
- :class:`Coordinator`: plans on several cells at once, or one mission over several cells
  (:mod:`repac_zenoh.multicell`), their liveliness watched;
- :class:`CellServer`: serves an Application (``repac serve`` builds one);
- :func:`session_config`: zenoh configuration with repac's safe defaults (loopback, no multicast);
  :func:`default_endpoint`: ``$REPAC_ZENOH_ENDPOINT``, else :data:`DEFAULT_ENDPOINT`.
"""

from .client import RemoteCell, RemoteMissionReport, RemoteTask, connect
from .coordinator import CellOutcome, Coordinator
from .errors import CellLost, CellNotFound, PayloadError, RemoteError
from .multicell import MultiCellOutcome, MultiCellPlan
from .server import CellServer
from .zconfig import DEFAULT_ENDPOINT, default_endpoint, session_config

__all__ = ["DEFAULT_ENDPOINT", "CellLost", "CellOutcome", "Coordinator", "CellNotFound", "CellServer", "MultiCellOutcome",
           "MultiCellPlan", "PayloadError", "RemoteCell",
           "RemoteError", "RemoteMissionReport", "RemoteTask", "connect", "default_endpoint", "session_config"]
