"""The comparator's tasks, one panel each, hosted by the dock's ``QgsPanelWidgetStack`` (the shape
of DataPlotly's dock): a menu panel lists the tasks, each opens its panel with a back arrow.

A panel is a :class:`ComparatorPanel`: its widgets, what it draws on the views
(:meth:`~ComparatorPanel.markers`), what a click on a view means to it
(:meth:`~ComparatorPanel.clicked`), a one-line state for the menu (:meth:`~ComparatorPanel.summary`)
and what it does when a project is opened, a task runs or a solution arrives. The state lives
in the dock's Qt-free :class:`~..session.ComparatorSession`; every core call goes through the
dock's task runner (:meth:`ComparatorDock.start_task`).

A new task (a DEM, …) is one more class in :data:`PANELS` (the review of automatic control was one).
"""

from __future__ import annotations

from qgis.gui import QgsPanelWidget
from qgis.PyQt.QtCore import QCoreApplication, Qt
from qgis.PyQt.QtWidgets import QLabel, QPushButton, QSizePolicy, QVBoxLayout


def tr(text: str) -> str:
    return QCoreApplication.translate("ComparatorPanel", text)


class ComparatorPanel(QgsPanelWidget):
    """One task of the comparator (see the package docstring)."""

    KEY = ""  # a stable name ("fiducials", …): dock.panel(KEY)

    def __init__(self, dock) -> None:
        super().__init__()
        self.dock = dock
        self.session = dock.session
        self.setDockMode(True)
        self.setAutoDelete(False)  # reused: the stack only hides it when the back arrow is pressed
        self.setPanelTitle(self.title())

    # what a panel says about itself
    def title(self) -> str:
        raise NotImplementedError

    def summary(self) -> str:
        """The task's state in one line, for the menu."""
        return ""

    # what a panel reacts to (defaults: nothing)
    def set_idle(self, idle: bool) -> None:
        """A task started (False) or ended (True): its buttons follow."""

    def project_opened(self) -> None:
        """The session holds a new project."""

    def solved(self) -> None:
        """The session holds a new solution."""

    def clicked(self, photo: str, x: float, y: float) -> bool:
        """A click on a view (scan px); True when the panel used it."""
        return False

    def markers(self, photo: str) -> list:
        """What the panel draws on the view of ``photo`` (``view.Marker``)."""
        return []


class MenuPanel(QgsPanelWidget):
    """The stack's main panel: one button per task and its state under it."""

    def __init__(self, dock, panels: list[ComparatorPanel]) -> None:
        super().__init__()
        self.dock = dock
        self.setDockMode(True)
        self.setPanelTitle(tr("aerotri comparator"))
        lay = QVBoxLayout(self)
        lay.setContentsMargins(2, 2, 2, 2)
        self.buttons: dict[str, QPushButton] = {}
        self.labels: dict[str, QLabel] = {}
        for panel in panels:
            button = QPushButton(panel.title())
            button.setObjectName(f"comparatorOpen_{panel.KEY}")
            button.setSizePolicy(QSizePolicy.Expanding, QSizePolicy.Fixed)
            button.clicked.connect(lambda _c=False, key=panel.KEY: dock.show_panel(key))
            label = QLabel()
            label.setWordWrap(True)
            label.setIndent(12)
            label.setTextInteractionFlags(Qt.TextSelectableByMouse)
            lay.addWidget(button)
            lay.addWidget(label)
            self.buttons[panel.KEY], self.labels[panel.KEY] = button, label
        lay.addStretch(1)

    def refresh(self, panels: list[ComparatorPanel]) -> None:
        for panel in panels:
            self.labels[panel.KEY].setText(panel.summary())


# the tasks in the order of the menu: a new task is one more class here
from .auto_control import AutoControlPanel  # noqa: E402
from .control import ControlPanel  # noqa: E402
from .fiducials import FiducialsPanel  # noqa: E402 - the panels import ComparatorPanel from above
from .solution import SolutionPanel  # noqa: E402
from .ties import TiesPanel  # noqa: E402

PANELS: list[type[ComparatorPanel]] = [FiducialsPanel, TiesPanel, ControlPanel, AutoControlPanel, SolutionPanel]
