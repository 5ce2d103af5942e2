"""The project CRS as QGIS objects, made where QGIS 3.22 keeps them healthy, and the check that a
result file carries it.

**Why (issue 27, defect 2: a GeoPackage written with ``srs_id 0``).** QGIS 3.22 caches every
``QgsCoordinateReferenceSystem`` it builds (by EPSG code, WKT, PROJ string) and shares the cached
object's data, PROJ object included, with every later CRS of the same definition. A CRS built
first on a ``QgsTask``'s worker thread owns a PROJ object of that thread's PROJ context. When the
pooled thread expires (``QThreadPool``: after 30 s idle) its context is destroyed and the shared
PROJ object with it: the cached CRS stays ``isValid()`` but ``toWkt()`` returns an empty string,
on every thread, until the cache is cleared. ``QgsVectorFileWriter`` then hands GDAL an empty
SRS and the GeoPackage's tables get ``srs_id 0`` ("Undefined geographic SRS"); later uses may
crash (``toProj`` in an expression context). The plugin built the result layers' CRS inside its
task (``solution_crs`` on the worker), so a *Solve again* more than 30 s after the run that had
built it wrote such a file — seen once in four tries, reproduced every time with a short thread
expiry (``tests/plugin/test_desktop.py::test_results_geopackage_carries_the_project_crs``).

So: the CRS is made on the GUI thread (:func:`project_crs`), whose PROJ context lives as long as
QGIS, after clearing the cache of any entry a dead thread may have left; the task only uses it;
and a staged GeoPackage whose spatial tables do not carry it is refused (:func:`crs_problems`).
"""

from __future__ import annotations

from qgis.core import QgsCoordinateReferenceSystem
from qgis.PyQt.QtCore import QCoreApplication, QThread

from .layers import LOCAL_CRS_WKT, is_local, solution_crs


def tr(text: str) -> str:
    return QCoreApplication.translate("aerotri_crs", text)


def on_gui_thread() -> bool:
    app = QCoreApplication.instance()
    return app is not None and QThread.currentThread() == app.thread()


def healthy(crs: QgsCoordinateReferenceSystem) -> bool:
    """Valid, and its PROJ object alive (a CRS whose thread's context is gone has an empty WKT)."""
    return crs.isValid() and bool(crs.toWkt())


def project_crs(crs_text: str, crs_wkt: str = "") -> QgsCoordinateReferenceSystem:
    """The QGIS CRS of ``[project] crs`` (LOCAL: the engineering CRS "aerotri LOCAL"), built on the
    GUI thread from a cleared cache, so that no worker thread's PROJ context backs it.

    :raises RuntimeError: called from another thread (a programming error, never a user's).
    """
    if not on_gui_thread():
        raise RuntimeError("project_crs() must be called on the GUI thread (qgis_io/crs.py)")
    QgsCoordinateReferenceSystem.invalidateCache()
    return solution_crs(crs_text, crs_wkt)


def expected_wkt(crs: QgsCoordinateReferenceSystem) -> str:
    """The WKT a result file must carry (GDAL's preferred flavour, as QgsVectorFileWriter gives it)."""
    return crs.toWkt(QgsCoordinateReferenceSystem.WKT_PREFERRED_GDAL) if crs.isValid() else ""


def crs_problems(gpkg_path: str, wkt: str) -> list[str]:
    """The spatial tables of a GeoPackage whose CRS is not ``wkt`` (one line each: the table, its
    ``srs_id`` and the CRS's name); empty when every one carries it. Safe on any thread (GDAL only).

    :param wkt: the expected CRS (:func:`expected_wkt`); empty: every table must have no CRS.
    """
    from osgeo import ogr, osr

    expected = None
    if wkt:
        expected = osr.SpatialReference()
        if expected.ImportFromWkt(wkt) != 0:
            return [tr("the project CRS cannot be read back: {wkt}").format(wkt=wkt[:80])]
    ds = ogr.Open(str(gpkg_path))
    if ds is None:
        return [tr("{path} cannot be opened").format(path=gpkg_path)]
    problems = []
    try:
        ids = {}
        sql = ds.ExecuteSQL("SELECT table_name, srs_id FROM gpkg_geometry_columns")
        if sql is not None:
            ids = {f.GetField(0): f.GetField(1) for f in sql}
            ds.ReleaseResultSet(sql)
        for table, srs_id in ids.items():
            layer = ds.GetLayerByName(table)
            got = layer.GetSpatialRef() if layer is not None else None
            name = got.GetName() if got is not None else "none"
            if expected is None:
                ok = got is None or srs_id in (-1, 0)
            else:
                ok = got is not None and srs_id not in (-1, 0) and bool(got.IsSame(
                    expected, ["IGNORE_DATA_AXIS_TO_SRS_AXIS_MAPPING=YES",
                               "CRITERION=EQUIVALENT_EXCEPT_AXIS_ORDER_GEOGCRS"]))
            if not ok:
                problems.append(tr("table {table}: srs_id {srs_id} ({name})").format(
                    table=table, srs_id=srs_id, name=name))
    finally:
        ds = None  # noqa: F841 - closes the file
    return problems


def describe(crs_text: str) -> str:
    """How a project CRS is named in messages."""
    return tr("the engineering CRS \"aerotri LOCAL\"") if is_local(crs_text) else crs_text


__all__ = ["LOCAL_CRS_WKT", "crs_problems", "describe", "expected_wkt", "healthy", "on_gui_thread", "project_crs"]
