"""Ground control from a modern orthophoto and a DEM (Qt-free): photos without a surveyed point.

``control_from_reference(ControlRequest) -> ControlResult`` (``run``): from the photos'
approximate positions (a flight index) and their tie points, orthophotos of the current
solution are matched to the reference (the correlation of gradient directions, coarse to fine;
SIFT as a second opinion), each match cast back into its scan and refined there by
least-squares matching; E, N from the reference, H from the DEM; RANSAC per photo and the
bundle's data snooping reject matches on changed ground; the rounds repeat on the improved
solution until nothing changes. The control rows (``source = auto``) and their image
measurements go into the project's tables. ``read_auto_control(project)`` (``tables``) reads
them back with their image positions, states and reasons (what the comparator dock shows),
``decide_auto_control(project, accept, reject)`` records a person's verdict on them;
``reference_extent(project)`` the box of the block a reference must cover and
``scan_ground_pixel_m(project)`` the pixel it needs (for a basemap rendered in QGIS).

Modules: ``request`` (the typed request and result), ``level`` (the first solution, levelled
on the DEM), ``reference`` (the reference in the project CRS), ``grids`` (rasters on grids in
memory), ``gradients`` (gradient-direction correlation), ``coarse`` (rotation and shift of an
orthophoto), ``candidates`` (where to look), ``transform`` (similarity, affine, RANSAC),
``fine`` (one photo's matching, in the orthophoto and in the scan), ``tables`` (the project's
tables), ``run`` (the rounds). The command line (``aerotri measure control``) and the
Processing algorithm (``aerotri:control_from_reference``) are thin shells over it.
"""

from __future__ import annotations

__all__ = ["AutoControlPoint", "AutoObservation", "ControlRequest", "ControlResult", "PhotoSummary",
           "control_from_reference", "decide_auto_control", "read_auto_control", "reference_extent",
           "scan_ground_pixel_m"]

_WHERE = {
    "request": ["AutoControlPoint", "AutoObservation", "ControlRequest", "ControlResult", "PhotoSummary"],
    "run": ["control_from_reference", "reference_extent", "scan_ground_pixel_m"],
    "tables": ["decide_auto_control", "read_auto_control"],
}
_MODULE_OF = {name: module for module, names in _WHERE.items() for name in names}


def __getattr__(name: str):
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    from importlib import import_module

    value = getattr(import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value
