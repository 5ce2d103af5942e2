"""Automatic measurement on the scans of a project (Qt-free): fiducials, tie points, point transfer.

The library API (a typed request in, a result out; the CLI ``aerotri measure`` and the
Processing algorithms are thin shells over it):

* ``measure_fiducials(FiducialRequest) -> FiducialResult`` (``fiducials``): every mark of
  ``[camera.fiducials_mm]`` on every film scan, the scan's orientation, the interior
  orientation's residuals per mark; writes the fiducial table.
* ``match_tie_points(TieRequest) -> TieResult`` (``ties``): tie points matched, refined to
  sub-pixel and selected per model and per pair across strips; added to the image-point table.
* ``learn_from_click(project, TemplateClick) -> MarkTemplate`` (``fiducials``): the template of
  one kind of marks cut from one click on one mark (what the comparator shows before measuring).
* ``predict_point(PredictRequest) -> PredictResult`` (``predict``): a point clicked on one
  photo predicted on the others from the orientation or the tie points, refined by
  least-squares matching — what the comparator dock calls.

Building blocks: ``templates`` (fiducial templates: built-in shapes, marks cut from a scan),
``learn`` (templates learned from the scans, or from one click), ``mark_looks`` (the kinds of
marks of a camera), ``fiducial_search`` and ``labelling`` (the steps of the fiducials),
``tie_pairs``, ``tie_tracks``, ``tie_select``, ``tie_refine`` (the steps of the ties),
``correlate`` (NCC, sub-pixel peaks,
least-squares matching), ``matching_backend`` (the one OpenCV adapter, numpy fallback),
``overview`` (photo-aligned overviews, overlap by masked NCC), ``scans`` (the project's
cameras, strips and scans before there are measurements). Images are read only through
``aerotri_core.raster``, by windows and overviews.
"""

from __future__ import annotations

__all__ = [
    "FiducialRequest", "FiducialResult", "MarkResult", "MarkTemplate", "PhotoFiducials", "measure_fiducials",
    "check_fiducial_fits", "TemplateClick", "template_click", "learn_from_click",
    "TieRequest", "TieResult", "TiePoint", "TieGap", "match_tie_points",
    "PredictRequest", "PredictResult", "Prediction", "predict_point", "refine_on",
    "Template", "builtin_template", "draw_shape", "template_from_image", "template_from_scan",
    "MemoryScan", "MemoryScans", "ProjectScans", "ScanSource",
]

# where each public name lives; imported on first use (PEP 562), so that importing one building
# block (the command line's parser reads ``templates``) does not load the matching (scipy.signal…)
_WHERE = {
    "fiducials": ["FiducialRequest", "FiducialResult", "MarkResult", "MarkTemplate", "PhotoFiducials",
                  "measure_fiducials", "learn_from_click", "check_fiducial_fits"],
    "learn": ["TemplateClick", "template_click"],
    "predict": ["Prediction", "PredictRequest", "PredictResult", "predict_point", "refine_on"],
    "scans": ["MemoryScan", "MemoryScans", "ProjectScans", "ScanSource"],
    "templates": ["Template", "builtin_template", "draw_shape", "template_from_image", "template_from_scan"],
    "ties": ["TieGap", "TiePoint", "TieRequest", "TieResult", "match_tie_points"],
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
