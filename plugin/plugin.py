"""The plugin object QGIS loads: a menu entry, a toolbar button and the Processing provider."""

from __future__ import annotations

import sys

from qgis.core import QgsApplication, QgsProject
from qgis.PyQt.QtCore import QCoreApplication, QLocale, QSettings, Qt, QTranslator
from qgis.PyQt.QtGui import QIcon
from qgis.PyQt.QtWidgets import QAction

from .paths import I18N_DIR, icon_path
from .processing.provider import AerotriProvider
from .qgis_io.project_link import ProjectLink
from .qgis_io.results import unreference

MENU = "&aerotri"


def tr(text: str) -> str:
    return QCoreApplication.translate("AerotriPlugin", text)


def translation_file(locale: str | None = None) -> str | None:
    """``i18n/aerotri_<locale>.qm`` (then ``aerotri_<language>.qm``) for QGIS's user locale, if
    the plugin ships one; None for none (the texts stay English)."""
    if locale is None:
        locale = str(QSettings().value("locale/userLocale", "") or QLocale().name())
    for name in dict.fromkeys((locale, locale[:2])):
        path = I18N_DIR / f"aerotri_{name}.qm"
        if name and path.is_file():
            return str(path)
    return None


def forget_modules(package: str) -> list[str]:
    """Drop every module of the plugin package from ``sys.modules``; the names dropped.

    QGIS's unload forgets the modules its import hook saw, which misses the parent packages
    of modules imported by relative imports (``aerotri.processing``, ``aerotri.aerotri_core.results``,
    …); without this a reload would run with some stale modules.
    """
    gone = [name for name in sys.modules if name.startswith(package + ".")]
    for name in gone:
        del sys.modules[name]
    return gone


class AerotriPlugin:
    """Registers the provider in :meth:`initProcessing` (no ``iface`` needed) and the GUI in
    :meth:`initGui`."""

    def __init__(self, iface) -> None:
        self.iface = iface
        self.provider: AerotriProvider | None = None
        self.action: QAction | None = None
        self.dialog = None  # the AerotriDialog, made on first use
        self.comparator_action: QAction | None = None
        self.comparator = None  # the ComparatorDock, made on first use
        self.translator: QTranslator | None = None
        self.link: ProjectLink | None = None  # the QGIS project's aerotri project, for the dialog and the dock
        self._unreferencing = False  # unreference connected to QgsProject.layersAdded
        self._install_translator()

    def _install_translator(self) -> None:
        path = translation_file()
        if path is None:
            return
        translator = QTranslator()
        if translator.load(path):
            QCoreApplication.installTranslator(translator)
            self.translator = translator

    # --- Processing -------------------------------------------------------------------
    def initProcessing(self) -> None:  # noqa: N802 - QGIS API name
        """Add the ``aerotri`` Processing provider (idempotent; never touches iface)."""
        if self.provider is None:
            self.provider = AerotriProvider()
            QgsApplication.processingRegistry().addProvider(self.provider)

    # --- GUI --------------------------------------------------------------------------
    def initGui(self) -> None:  # noqa: N802 - QGIS API name
        self.initProcessing()
        if not self._unreferencing:  # LOCAL result layers get no CRS, also Processing's (qgis_io.results)
            QgsProject.instance().layersAdded.connect(unreference)
            self._unreferencing = True
        if self.iface is None:
            return
        if self.link is None:
            self.link = ProjectLink(QgsProject.instance())
        self.action = QAction(QIcon(icon_path()), tr("Aerotriangulation…"), self.iface.mainWindow())
        self.action.setObjectName("aerotriRunAction")
        self.action.setToolTip(tr("aerotri: analytical aerotriangulation of aerial photographs"))
        self.action.triggered.connect(self.show_dialog)
        self.iface.addPluginToMenu(MENU, self.action)
        self.iface.addToolBarIcon(self.action)
        self.comparator_action = QAction(tr("Comparator (measure on the scans)…"), self.iface.mainWindow())
        self.comparator_action.setObjectName("aerotriComparatorAction")
        self.comparator_action.triggered.connect(self.show_comparator)
        self.iface.addPluginToMenu(MENU, self.comparator_action)

    def show_dialog(self) -> None:
        """Show (and make on first use) the aerotri dialog."""
        if self.dialog is None:
            from .gui.dialog import AerotriDialog

            self.dialog = AerotriDialog(self.iface, self.iface.mainWindow(), link=self.link)
            self.dialog.measureRequested.connect(self.measure_in_comparator)
        self.dialog.show()
        self.dialog.raise_()
        self.dialog.activateWindow()

    def show_comparator(self) -> None:
        """Show (and make on first use) the comparator dock."""
        if self.comparator is None:
            from .gui.comparator.dock import ComparatorDock

            self.comparator = ComparatorDock(self.iface, self.iface.mainWindow(), link=self.link)
            self.iface.addDockWidget(Qt.RightDockWidgetArea, self.comparator)
        self.comparator.show()
        self.comparator.raise_()
        path = self.link.path() if self.link is not None else None
        if path and self.comparator.project_path is None:
            self.comparator.open_project(path)  # the QGIS project's aerotri project

    def measure_in_comparator(self, path: str) -> None:
        """The dialog's "Measure in the comparator": the dock, with that project open."""
        self.show_comparator()
        if self.comparator.project_path != path:
            self.comparator.open_project(path)

    def unload(self) -> None:
        """Remove everything :meth:`initGui` and :meth:`initProcessing` added."""
        if self.comparator is not None:
            self.comparator.shutdown()
            self.iface.removeDockWidget(self.comparator)
            self.comparator.deleteLater()
            self.comparator = None
        if self.comparator_action is not None and self.iface is not None:
            self.iface.removePluginMenu(MENU, self.comparator_action)
            self.comparator_action.deleteLater()
        self.comparator_action = None
        if self.dialog is not None:
            self.dialog.shutdown()
            self.dialog.close()
            self.dialog.deleteLater()
            self.dialog = None
        if self.action is not None and self.iface is not None:
            self.iface.removePluginMenu(MENU, self.action)
            self.iface.removeToolBarIcon(self.action)
            self.action.deleteLater()
        self.action = None
        if self.provider is not None:
            QgsApplication.processingRegistry().removeProvider(self.provider)
            self.provider = None
        if self._unreferencing:
            QgsProject.instance().layersAdded.disconnect(unreference)
            self._unreferencing = False
        if self.link is not None:
            self.link.disconnect_project()
            self.link = None
        if self.translator is not None:
            QCoreApplication.removeTranslator(self.translator)
            self.translator = None
        forget_modules(__package__)
