"""repac-dashboard: ipywidgets faces over repac's public API, for notebooks.

- :class:`Dashboard`: everything below in one widget.
- :class:`SkillsView`: installed skills, load report, self-descriptions.
- :class:`TaskPanel`: plan / mission editor, run, hold / unhold / stop / abort / reset,
  live PackML states and a progress bar; the kernel stays free while the robot works.
- :class:`BlackboardView`, :class:`KBView`: live and editable blackboard; KB atoms.
- :class:`TimelineView`: a recorded task (execution record) as a timeline, and its replay
  (:class:`Timeline` is the data behind it).
- :class:`CellView`: the meshcat view of the simulated cell, over the Jupyter connection
  (:class:`MeshcatWidget`: works on a remote kernel) or an IFrame to a server on 127.0.0.1.

The core never imports this package.
"""

from .board import BlackboardView, KBView
from .cellview import CellView, show_frame
from .dashboard import Dashboard
from .dispatch import UiDispatcher
from .meshcat_widget import MeshcatWidget, WidgetWindow
from .skills import SkillsView
from .tasks import TaskPanel, plan_text
from .timeline import Timeline
from .timeline_view import TimelineView

__all__ = ["BlackboardView", "CellView", "Dashboard", "KBView", "MeshcatWidget", "SkillsView", "TaskPanel",
           "Timeline", "TimelineView", "UiDispatcher", "WidgetWindow", "plan_text", "show_frame"]
