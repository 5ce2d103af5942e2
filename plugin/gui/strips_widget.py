"""Editing the strips of a project: names, heights, and the photos of each in flight order."""

from __future__ import annotations

from typing import Callable

from qgis.PyQt.QtCore import QT_TRANSLATE_NOOP, QCoreApplication
from qgis.PyQt.QtWidgets import (
    QAbstractItemView,
    QHBoxLayout,
    QHeaderView,
    QLabel,
    QLineEdit,
    QListWidget,
    QPushButton,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

CONTEXT = "StripsWidget"


def tr(text: str) -> str:
    return QCoreApplication.translate(CONTEXT, text)


class StripsError(ValueError):
    """The strips as entered cannot be written; the message names the strip."""


def _float(text: str, what: str) -> float:
    try:
        return float(text.strip())
    except ValueError:
        raise StripsError(tr("{what} must be a number in metres, got {text!r}").format(
            what=what, text=text.strip())) from None


class StripsWidget(QWidget):
    """A table of strips (name, flying height, ground height) and, for the selected strip,
    an editable list of its photos in flight order (drag to reorder)."""

    HEADERS = [QT_TRANSLATE_NOOP(CONTEXT, "Name"), QT_TRANSLATE_NOOP(CONTEXT, "Flying height (m)"),
               QT_TRANSLATE_NOOP(CONTEXT, "Ground height (m)")]

    def __init__(self, photos_source: Callable[[], list[str]] | None = None,
                 parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self._photos_source = photos_source
        self._photos: list[list[str]] = []
        self._current = -1

        self.table = QTableWidget(0, len(self.HEADERS), self)
        self.table.setHorizontalHeaderLabels([tr(h) for h in self.HEADERS])
        self.table.horizontalHeader().setSectionResizeMode(QHeaderView.Stretch)
        self.table.setSelectionBehavior(QAbstractItemView.SelectRows)
        self.table.setSelectionMode(QAbstractItemView.SingleSelection)
        self.table.currentCellChanged.connect(self._row_changed)

        self.photo_list = QListWidget(self)
        self.photo_list.setObjectName("stripPhotos")
        self.photo_list.setDragDropMode(QAbstractItemView.InternalMove)
        self.photo_list.setSelectionMode(QAbstractItemView.ExtendedSelection)
        self.new_photo = QLineEdit(self)
        self.new_photo.setPlaceholderText(tr("photo id"))
        self.new_photo.returnPressed.connect(self._add_photo)

        buttons = {  # keyed by the untranslated text
            QT_TRANSLATE_NOOP(CONTEXT, "Add strip"): self.add_strip,
            QT_TRANSLATE_NOOP(CONTEXT, "Remove strip"): self._remove_strip,
            QT_TRANSLATE_NOOP(CONTEXT, "Fill from image points"): self._fill,
            QT_TRANSLATE_NOOP(CONTEXT, "Up"): lambda: self._move(-1),
            QT_TRANSLATE_NOOP(CONTEXT, "Down"): lambda: self._move(1),
            QT_TRANSLATE_NOOP(CONTEXT, "Reverse"): self._reverse,
            QT_TRANSLATE_NOOP(CONTEXT, "Remove photo"): self._remove_photos,
            QT_TRANSLATE_NOOP(CONTEXT, "Add photo"): self._add_photo,
        }
        self.buttons = {}
        for text, slot in buttons.items():
            button = QPushButton(tr(text), self)
            button.clicked.connect(slot)
            self.buttons[text] = button

        strip_row = QHBoxLayout()
        for text in ("Add strip", "Remove strip", "Fill from image points"):
            strip_row.addWidget(self.buttons[text])
        photo_row = QHBoxLayout()
        for text in ("Up", "Down", "Reverse", "Remove photo"):
            photo_row.addWidget(self.buttons[text])
        add_row = QHBoxLayout()
        add_row.addWidget(self.new_photo)
        add_row.addWidget(self.buttons["Add photo"])

        layout = QVBoxLayout(self)
        layout.addWidget(QLabel(tr("Strips (a single row writes [strip], several write [[strips]]):")))
        layout.addWidget(self.table, 1)
        layout.addLayout(strip_row)
        layout.addWidget(QLabel(tr("Photos of the selected strip, in flight order (drag to reorder):")))
        layout.addWidget(self.photo_list, 2)
        layout.addLayout(photo_row)
        layout.addLayout(add_row)
        self.add_strip()

    # --- strips -----------------------------------------------------------------------
    def add_strip(self, name: str = "", flying_height_m: float = 1500.0, ground_height_m: float = 0.0,
                  photos: list[str] | None = None) -> int:
        self._store()
        row = self.table.rowCount()
        self.table.insertRow(row)
        values = [name or f"S{row + 1}", repr(float(flying_height_m)), repr(float(ground_height_m))]
        for col, text in enumerate(values):
            self.table.setItem(row, col, QTableWidgetItem(text))
        self._photos.append(list(photos or []))
        self.table.setCurrentCell(row, 0)
        self._load(row)
        return row

    def _remove_strip(self) -> None:
        row = self.table.currentRow()
        if row < 0 or self.table.rowCount() <= 1:
            return
        self._current = -1
        self.table.removeRow(row)
        del self._photos[row]
        self._load(self.table.currentRow())

    def _row_changed(self, row: int, _col: int, _prev_row: int, _prev_col: int) -> None:
        self._store()
        self._load(row)

    def _store(self) -> None:
        if 0 <= self._current < len(self._photos):
            items = (self.photo_list.item(i) for i in range(self.photo_list.count()))
            self._photos[self._current] = [item.text() for item in items]

    def _load(self, row: int) -> None:
        self._current = row
        self.photo_list.clear()
        if 0 <= row < len(self._photos):
            self.photo_list.addItems(self._photos[row])

    # --- photos of the current strip ------------------------------------------------------
    def set_photos(self, photos: list[str]) -> None:
        """Replace the photos of the selected strip."""
        self.photo_list.clear()
        self.photo_list.addItems([str(p) for p in photos])
        self._store()

    def _fill(self) -> None:
        if self._photos_source is not None:
            self.set_photos(self._photos_source())

    def _add_photo(self) -> None:
        text = self.new_photo.text().strip()
        if text:
            self.photo_list.addItem(text)
            self.new_photo.clear()
            self._store()

    def _remove_photos(self) -> None:
        for item in self.photo_list.selectedItems():
            self.photo_list.takeItem(self.photo_list.row(item))
        self._store()

    def _reverse(self) -> None:
        self._store()
        self.set_photos(list(reversed(self._photos[self._current])) if self._current >= 0 else [])

    def _move(self, step: int) -> None:
        row = self.photo_list.currentRow()
        target = row + step
        if row < 0 or not 0 <= target < self.photo_list.count():
            return
        item = self.photo_list.takeItem(row)
        self.photo_list.insertItem(target, item)
        self.photo_list.setCurrentRow(target)
        self._store()

    # --- the result -------------------------------------------------------------------------
    def strips(self) -> list[dict]:
        """The strips as project tables: name, photos, flying_height_m, ground_height_m.

        :raises StripsError: a strip without photos, a photo in two strips, or a height that
            is not a number.
        """
        self._store()
        out, seen = [], {}
        for row in range(self.table.rowCount()):
            name = self._cell(row, 0) or f"S{row + 1}"
            photos = self._photos[row]
            if len(photos) < 2:
                raise StripsError(tr("strip {name!r}: needs at least two photos in flight order, has {count}").format(
                    name=name, count=len(photos)))
            for photo in photos:
                if photo in seen:
                    raise StripsError(tr("photo {photo!r} is in strip {first!r} and in strip {name!r}").format(
                        photo=photo, first=seen[photo], name=name))
                seen[photo] = name
            heights = [self._cell(row, 1), self._cell(row, 2)]
            out.append({
                "name": name,
                "photos": list(photos),
                "flying_height_m": _float(heights[0], tr("strip {name!r}: the flying height").format(name=name)),
                "ground_height_m": _float(heights[1], tr("strip {name!r}: the ground height").format(name=name)),
            })
        return out

    def _cell(self, row: int, col: int) -> str:
        item = self.table.item(row, col)
        return item.text().strip() if item is not None else ""

    def sizeHint(self):  # noqa: N802 - Qt API name
        hint = super().sizeHint()
        hint.setHeight(max(hint.height(), 360))
        return hint

