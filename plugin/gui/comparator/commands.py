"""The comparator's undo steps: a measurement (the person's click and the matches the core found
for it, one step even though the matches arrive later from a task)."""

from __future__ import annotations

import itertools

from qgis.PyQt.QtCore import QCoreApplication
from qgis.PyQt.QtWidgets import QUndoCommand

_tokens = itertools.count(1)


def tr(text: str) -> str:
    return QCoreApplication.translate("ComparatorDock", text)


def new_token() -> int:
    """A measurement's id: the matches of a click merge into the click's step."""
    return next(_tokens)


class MeasureCommand(QUndoCommand):
    """Set positions of one point on photos: {photo: (old, new)} (None: no position). Steps with
    the same token merge (:meth:`mergeWith`), so Ctrl+Z removes the click and its matches."""

    ID = 2719

    def __init__(self, dock, point: str, positions: dict, text: str, token: int):
        super().__init__(text)
        self.dock, self.point, self.token = dock, point, token
        obs = dock.session.observations.get(point, {})
        self.changes = {photo: (obs.get(photo), xy) for photo, xy in positions.items()}
        self._done = False

    def _apply(self, new: bool) -> None:
        for photo, (old, value) in self.changes.items():
            self.dock.session.set_observation(self.point, photo, value if new else old)
        self.dock.refresh_markers()

    def redo(self) -> None:
        self._apply(True)
        if self._done:
            self.dock.say(tr("Redone: {what}").format(what=self.text()))
        self._done = True

    def undo(self) -> None:
        self._apply(False)
        self.dock.say(tr("Undone: {what}").format(what=self.text()))

    def id(self) -> int:  # noqa: A003 - Qt API name
        return self.ID

    def mergeWith(self, other) -> bool:  # noqa: N802 - Qt API name
        if not isinstance(other, MeasureCommand) or other.token != self.token or other.point != self.point:
            return False
        for photo, (old, new) in other.changes.items():
            first = self.changes.get(photo, (old, None))[0]
            self.changes[photo] = (first, new)
        return True
