"""Runs inside the QGIS desktop (``qgis --code agent.py``): answers the session driver's questions.

The driver (``tests/desktop/session.py``) drives the desktop with real X events (xdotool); it only
asks this agent where things are and what state they are in: it writes ``NNNN.py`` snippets into
``$AEROTRI_AGENT_DIR``, the agent runs each once on the GUI thread (a QTimer; it keeps running in
the nested event loop of a modal dialog) and writes ``NNNN.json`` with ``result`` (or ``error``).
Snippets read; they never click or type for the person.
"""

import json
import os
import traceback

import qgis.utils
from qgis.core import QgsProject
from qgis.PyQt.QtCore import QCoreApplication, QTimer
from qgis.PyQt.QtWidgets import QApplication, QWidget

FOLDER = os.environ["AEROTRI_AGENT_DIR"]
_running: set = set()


def widgets(cls: str | None = None, name: str | None = None, text: str | None = None, visible: bool = True):
    """Every widget of the application (class name, object name, text/title), visible ones by default."""
    found = []
    for top in QApplication.topLevelWidgets():
        for w in [top, *top.findChildren(QWidget)]:
            if visible and not w.isVisible():
                continue
            if cls and w.metaObject().className() != cls and type(w).__name__ != cls:
                continue
            if name and w.objectName() != name:
                continue
            if text is not None:
                label = w.text() if hasattr(w, "text") and callable(w.text) else w.windowTitle()
                if str(label).replace("&", "") != text:
                    continue
            found.append(w)
    return found


def rect(w) -> list[int]:
    """A widget's rectangle on the screen: x, y, width, height."""
    p = w.mapToGlobal(w.rect().topLeft())
    return [p.x(), p.y(), w.width(), w.height()]


def centre(w) -> list[int]:
    x, y, wd, ht = rect(w)
    return [x + wd // 2, y + ht // 2]


def action_centre(container, text: str) -> list[int] | None:
    """The centre of an action (a menu bar's or a menu's item) called ``text`` on the screen."""
    for action in container.actions():
        if action.text().replace("&", "") == text:
            g = container.actionGeometry(action)
            p = container.mapToGlobal(g.center())
            return [p.x(), p.y()]
    return None


def open_menu():
    """The popup menu on screen, if any."""
    menus = [w for w in QApplication.topLevelWidgets() if w.metaObject().className() == "QMenu" and w.isVisible()]
    return menus[-1] if menus else None


def grab_screen(path: str) -> str:
    """The whole X screen as it is shown (the root window, window manager's frames included)."""
    QApplication.primaryScreen().grabWindow(0).save(path)
    return path


def item_centre(view, text: str) -> list[int] | None:
    """The centre on the screen of the item called ``text`` of a list or tree widget."""
    for item in view.findItems(text, __import__("qgis.PyQt.QtCore", fromlist=["Qt"]).Qt.MatchRecursive):
        r = view.visualItemRect(item)
        p = view.viewport().mapToGlobal(r.center())
        return [p.x(), p.y()]
    return None


def top(cls: str):
    """The visible top-level window of class ``cls`` (the last one)."""
    found = [w for w in QApplication.topLevelWidgets() if w.isVisible() and w.metaObject().className() == cls]
    return found[-1] if found else None


def as_combo(w):
    """A combo box, or the one inside a composite widget (Processing's layer parameter)."""
    from qgis.PyQt.QtWidgets import QComboBox

    return w if isinstance(w, QComboBox) else w.findChild(QComboBox)


def popup_item_centre(combo, text: str) -> list[int] | None:
    """With a combo box's list open: the centre on the screen of its item ``text`` (first match
    of the start of the text)."""
    combo = as_combo(combo)
    view = combo.view()
    if not view.isVisible():  # the popup not shown yet (a loaded machine): its geometry is not the screen's
        return None
    for row in range(combo.count()):
        if combo.itemText(row) == text or combo.itemText(row).startswith(text):
            index = view.model().index(row, combo.modelColumn(), view.rootIndex())
            view.scrollTo(index)
            r = view.visualRect(index)
            p = view.viewport().mapToGlobal(r.center())
            return [p.x(), p.y()]
    return None


def open_list_item_centre(text: str) -> list[int] | None:
    """The centre of the item ``text`` of the combo-box list open on the screen (an editor's)."""
    for view in widgets("QComboBoxListView"):
        model = view.model()
        for row in range(model.rowCount()):
            index = model.index(row, 0)
            if str(index.data()) == text:
                r = view.visualRect(index)
                p = view.viewport().mapToGlobal(r.center())
                return [p.x(), p.y()]
    return None


def _view_index(view, node):
    """The index of a layer tree node in the Layers panel's own model: since QGIS 3.18 the view shows
    a proxy (``QgsLayerTreeProxyModel``) of the layer tree model, whose indexes the view does not
    know (their visualRect is empty, isExpanded false)."""
    if hasattr(view, "node2index"):
        return view.node2index(node)
    return view.layerTreeModel().node2index(node)


def layer_node_rect(name: str) -> dict | None:
    """Where a layer's (or group's) row of the Layers panel is, in the panel's viewport: its rectangle
    (x, y, width, height), the viewport's width and the tree's indentation; None without such a node."""
    view = iface_().layerTreeView()
    root = QgsProject.instance().layerTreeRoot()
    nodes = [n for n in root.findLayers() if n.name() == name] or [g for g in root.findGroups(True) if g.name() == name]
    if not nodes:
        return None
    index = _view_index(view, nodes[0])
    view.scrollTo(index)
    QCoreApplication.processEvents()  # the scroll and a pending relayout done before the row is read
    r = view.visualRect(index)
    return {"rect": [r.x(), r.y(), r.width(), r.height()], "valid": r.isValid() and r.height() > 0,
            "viewport_width": view.viewport().width(), "indentation": view.indentation()}


def layer_node_centre(name: str, part: str = "name") -> list[int] | None:
    """A point on the screen of a layer's (or group's) row in the Layers panel, where a person clicks:
    on its name (``name``: past the check box and the icon, never beyond the panel's edge: the row of
    a tree is as wide as its widest row) or on a group's expand arrow (``arrow``); None when the row
    does not show (inside a collapsed group) or there is no such node."""
    from qgis.PyQt.QtCore import QPoint

    where = layer_node_rect(name)
    if where is None or not where["valid"]:
        return None
    x, y, w, h = where["rect"]
    if part == "arrow":
        px = x - where["indentation"] // 2
    else:
        px = min(x + 60, x + w - 2)
    px = max(1, min(px, where["viewport_width"] - 2))
    p = iface_().layerTreeView().viewport().mapToGlobal(QPoint(px, y + h // 2))
    return [p.x(), p.y()]


def under(x: int, y: int) -> dict:
    """What would take a click at screen (x, y): the widget there and its parents, and whatever grabs
    the mouse or the keyboard (a popup, a modal dialog, a grabber) — a session's diagnosis of a
    click that did not take."""
    from qgis.PyQt.QtGui import QCursor

    w = QApplication.widgetAt(x, y)
    chain = []
    while w is not None:
        chain.append(f"{w.metaObject().className()}:{w.objectName()}")
        w = w.parentWidget()

    def name(v):
        return None if v is None else f"{v.metaObject().className()}:{v.objectName()}:{v.windowTitle()}"

    pos = QCursor.pos()
    return {"at": chain, "cursor": [pos.x(), pos.y()], "mouse_grabber": name(QWidget.mouseGrabber()),
            "keyboard_grabber": name(QWidget.keyboardGrabber()), "popup": name(QApplication.activePopupWidget()),
            "modal": name(QApplication.activeModalWidget()), "active_window": name(QApplication.activeWindow()),
            "focus": name(QApplication.focusWidget()),
            "top_levels": [name(t) for t in QApplication.topLevelWidgets() if t.isVisible()]}


def collapsed_ancestor(name: str) -> str | None:
    """The name of the outermost collapsed group above the layer ``name``; None when its row shows."""
    view = iface_().layerTreeView()
    root = QgsProject.instance().layerTreeRoot()
    nodes = [n for n in root.findLayers() if n.name() == name]
    if not nodes:
        return None
    chain, parent = [], nodes[0].parent()
    while parent is not None and parent is not root:
        chain.append(parent)
        parent = parent.parent()
    for group in reversed(chain):
        if not view.isExpanded(_view_index(view, group)):
            return group.name()
    return None


def table_row_centre(table, text: str, column: int = 0) -> list[int] | None:
    """The centre on the screen of the first row of a QTableWidget whose cell in ``column`` reads
    ``text`` (scrolled into view first)."""
    for row in range(table.rowCount()):
        item = table.item(row, column)
        if item is not None and item.text() == text:
            table.scrollToItem(item)
            r = table.visualItemRect(item)
            p = table.viewport().mapToGlobal(r.center())
            return [p.x(), p.y()]
    return None


def iface_():
    return qgis.utils.iface


def dock():
    return plugin().comparator if plugin() is not None else None


def scan_to_screen(view, x: float, y: float) -> list[int]:
    """A scan pixel (x = column, y = row) of a comparator view on the screen."""
    from qgis.PyQt.QtCore import QPointF

    p = view.viewport().mapToGlobal(view.mapFromScene(QPointF(x, y)))
    return [p.x(), p.y()]


def scroll_state(w) -> list | None:
    """[the rectangle of the viewport of the scroll area ``w`` lies in, ``w``'s rectangle, the area's
    vertical scroll bar's (None when hidden)] on the screen; None when no scroll area holds it."""
    from qgis.PyQt.QtWidgets import QAbstractScrollArea

    parent = w.parentWidget()
    while parent is not None and not isinstance(parent, QAbstractScrollArea):
        parent = parent.parentWidget()
    if parent is None or parent.metaObject().className() in ("QgsMapCanvas",):
        return None
    bar = parent.verticalScrollBar()
    return [rect(parent.viewport()), rect(w), rect(bar) if bar.isVisible() else None]


def plugin():
    return qgis.utils.plugins.get("aerotri")


def layers() -> dict[str, str]:
    """layer id → name of every layer of the project."""
    return {i: layer.name() for i, layer in QgsProject.instance().mapLayers().items()}


def tree() -> list[str]:
    """The Layers panel as "group/…/layer" lines (visibility as [x] or [ ])."""
    out = []

    def walk(node, prefix):
        for child in node.children():
            mark = "[x]" if child.itemVisibilityChecked() else "[ ]"
            label = child.name() if hasattr(child, "name") else ""
            out.append(f"{prefix}{mark} {label}")
            if child.children():
                walk(child, prefix + "    ")

    walk(QgsProject.instance().layerTreeRoot(), "")
    return out


HELPERS = {name: value for name, value in globals().items() if callable(value) and not name.startswith("_")}


def _tick():
    for name in sorted(os.listdir(FOLDER)):
        if not name.endswith(".py") or name in _running:
            continue
        path = os.path.join(FOLDER, name)
        out = path[:-3] + ".json"
        if os.path.exists(out):
            continue
        _running.add(name)
        try:
            with open(path, encoding="utf-8") as fh:
                source = fh.read()
            space = {"iface": qgis.utils.iface, "result": None, **HELPERS}
            try:
                exec(compile(source, name, "exec"), space)  # noqa: S102 - the driver's own snippets
                answer = {"ok": True, "result": space.get("result")}
            except Exception:  # noqa: BLE001 - handed back to the driver
                answer = {"ok": False, "error": traceback.format_exc()}
            with open(out + ".tmp", "w", encoding="utf-8") as fh:
                json.dump(answer, fh, default=str)
            os.replace(out + ".tmp", out)
        finally:
            _running.discard(name)


qgis.utils._aerotri_agent_timer = QTimer()  # kept alive on a module, not in this script's namespace
qgis.utils._aerotri_agent_timer.timeout.connect(_tick)
qgis.utils._aerotri_agent_timer.start(100)
with open(os.path.join(FOLDER, "ready"), "w", encoding="utf-8") as fh:
    fh.write("ready\n")
