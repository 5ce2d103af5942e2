"""Automatic measurement on the scans of a project (Qt-free): fiducials, tie points, point transfer.

The library API (a typed request in, a result out; the CLI ``aerotri measure`` and the
Processing algorithms are thin shells over it):

* ``measure_fiducials(FiducialRequest) -> FiducialResult`` (``fiducials``): every mark of
  ``[camera.fiducials_mm]`` on every film scan, the scan's orientation, the interior
  orientation's residuals per mark; writes the fiducial table.
* ``match_tie_points(TieRequest) -> TieResult`` (``ties``): tie points matched, refined to
  sub-pixel and selected per model; added to the image-point table.
* ``predict_point(PredictRequest) -> PredictResult`` (``predict``): a point clicked on one
  photo predicted on the others from the orientation or the tie points, refined by
  least-squares matching — what the comparator dock calls.

Building blocks: ``templates`` (fiducial templates), ``correlate`` (NCC, sub-pixel peaks,
least-squares matching), ``matching_backend`` (the one OpenCV adapter, numpy fallback),
``overview`` (photo-aligned overviews, overlap by masked NCC), ``scans`` (the project's
cameras, strips and scans before there are measurements). Images are read only through
``aerotri_core.raster``, by windows and overviews.
"""

from __future__ import annotations

__all__ = [
    "FiducialRequest", "FiducialResult", "MarkResult", "PhotoFiducials", "measure_fiducials",
    "TieRequest", "TieResult", "TiePoint", "match_tie_points",
    "PredictRequest", "PredictResult", "Prediction", "predict_point", "refine_on",
    "Template", "builtin_template", "template_from_image", "template_from_scan",
]

# where each public name lives; imported on first use (PEP 562), so that importing one building
# block (the command line's parser reads ``templates``) does not load the matching (scipy.signal…)
_WHERE = {
    "fiducials": ["FiducialRequest", "FiducialResult", "MarkResult", "PhotoFiducials", "measure_fiducials"],
    "predict": ["Prediction", "PredictRequest", "PredictResult", "predict_point", "refine_on"],
    "templates": ["Template", "builtin_template", "template_from_image", "template_from_scan"],
    "ties": ["TiePoint", "TieRequest", "TieResult", "match_tie_points"],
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
