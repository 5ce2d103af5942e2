"""``aerotri:measure_fiducials``: find the fiducial marks on the scans (``aerotri measure fiducials``)."""

from __future__ import annotations

from qgis.core import (
    QgsProcessingException,
    QgsProcessingOutputFile,
    QgsProcessingOutputNumber,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFile,
    QgsProcessingParameterFileDestination,
    QgsProcessingParameterNumber,
    QgsProcessingParameterString,
)

from ..core import AerotriError, module
from .base import AerotriAlgorithm

STYLES = ["cross", "dot", "cross_in_circle", "notch"]
# TEMPLATE's options: the command line's styles, then "learn" (from the scans) and the default, None:
# the project's [camera.fiducial_mark], else learned (the indices of the styles are kept)
TEMPLATES = [*STYLES, "learn", None]
TEMPLATE_NAMES = [*STYLES, "learned from the scans", "the project's marks, else learned (default)"]
ORIENTATIONS = ["auto", "0", "90", "180", "270", "0m", "90m", "180m", "270m"]
BACKENDS = ["auto", "cv2", "numpy"]


def progress_of(feedback):
    """The core's progress callback onto Processing's feedback (percent and messages)."""
    last = {"m": None}

    def progress(fraction: float, message: str | None = None) -> None:
        feedback.setProgress(max(0.0, min(100.0, 100.0 * float(fraction))))
        if message and message != last["m"]:
            last["m"] = message
            feedback.pushInfo(str(message))

    return progress


def enum_value(alg, parameters, name, context, options):
    return options[alg.parameterAsEnum(parameters, name, context)]


class MeasureFiducialsAlgorithm(AerotriAlgorithm):
    """Every fiducial mark of ``[camera.fiducials_mm]`` on every film scan; the fiducial table."""

    TEMPLATE = "TEMPLATE"
    TEMPLATE_FILE = "TEMPLATE_FILE"
    TEMPLATE_FROM = "TEMPLATE_FROM"
    MARK_SIZE_MM = "MARK_SIZE_MM"
    THRESHOLD_UM = "THRESHOLD_UM"
    SCAN_RESOLUTION_UM = "SCAN_RESOLUTION_UM"
    ORIENTATION = "ORIENTATION"
    BACKEND = "BACKEND"
    OUT_TABLE = "OUT_TABLE"

    def name(self) -> str:
        return "measure_fiducials"

    def displayName(self) -> str:  # noqa: N802 - QGIS API name
        return self.tr("Measure fiducial marks on the scans")

    def shortHelpString(self) -> str:  # noqa: N802 - QGIS API name
        return self.tr(
            "Finds every fiducial mark of the camera (<code>[camera.fiducials_mm]</code>) on every scanned "
            "photo (<code>[photos] images</code>) and writes the fiducial table, as "
            "<code>aerotri measure fiducials</code> does. The scans may be turned by 90°/180°/270° or "
            "mirrored; all eight orientations are tried.<br><br>"
            "<b>TEMPLATE</b>: the mark's shape (cross, dot, cross_in_circle, notch, with MARK_SIZE_MM), learned "
            "from the scans, or (default) the project's <code>[camera.fiducial_mark]</code>, else learned: marks "
            "of one kind look alike across the scans; <b>TEMPLATE_FILE</b>: or a small image of one mark "
            "(centred), taken from a scan in orientation 0; <b>TEMPLATE_FROM</b>: or one mark clicked, "
            "<code>PHOTO:MARK:X,Y</code> (scan px): the template of its kind is cut there.<br>"
            "<b>MARK_SIZE_MM</b>: the size of a built-in mark on the film.<br>"
            "<b>THRESHOLD_UM</b>: marks whose residual of the interior-orientation fit exceeds this are "
            "flagged (µm on the film).<br>"
            "<b>SCAN_RESOLUTION_UM</b>: the scan pixel on the film; 0 = estimated from the scan size.<br>"
            "<b>ORIENTATION</b>: auto, or how every scan lies on the scanner (\"90m\" = turned 90° "
            "counter-clockwise, mirrored).<br>"
            "<b>OUT_TABLE</b>: the fiducial table to write; not set = the project's "
            "<code>[measurements] fiducial_marks</code>.<br>"
            "A mark not found is an error naming the photo and the mark; nothing is written then."
        )

    def initAlgorithm(self, config=None) -> None:  # noqa: N802 - QGIS API name
        self.add_project_parameter()
        self.addParameter(QgsProcessingParameterEnum(self.TEMPLATE, self.tr("Mark template"),
                                                     options=[self.tr(n) for n in TEMPLATE_NAMES],
                                                     defaultValue=len(TEMPLATES) - 1))
        self.addParameter(QgsProcessingParameterFile(self.TEMPLATE_FILE, self.tr("Mark template image (instead)"),
                                                     optional=True, fileFilter="Images (*.tif *.tiff *.png *.jpg)"))
        self.addParameter(QgsProcessingParameterString(self.TEMPLATE_FROM,
                                                       self.tr("Template from a clicked mark (PHOTO:MARK:X,Y)"),
                                                       optional=True))
        self.addParameter(QgsProcessingParameterNumber(self.MARK_SIZE_MM, self.tr("Mark size (mm)"),
                                                       QgsProcessingParameterNumber.Double, 2.0, minValue=0.1))
        self.addParameter(QgsProcessingParameterNumber(self.THRESHOLD_UM, self.tr("Flag residuals above (µm)"),
                                                       QgsProcessingParameterNumber.Double, 10.0, minValue=0.001))
        self.addParameter(QgsProcessingParameterNumber(self.SCAN_RESOLUTION_UM,
                                                       self.tr("Scan resolution (µm per pixel; 0 = estimate)"),
                                                       QgsProcessingParameterNumber.Double, 0.0, minValue=0.0))
        self.addParameter(QgsProcessingParameterEnum(self.ORIENTATION, self.tr("Scan orientation"),
                                                     options=ORIENTATIONS,
                                                     defaultValue=0))
        self.addParameter(QgsProcessingParameterEnum(self.BACKEND, self.tr("Matching backend"), options=BACKENDS,
                                                     defaultValue=0))
        self.addParameter(QgsProcessingParameterFileDestination(
            self.OUT_TABLE, self.tr("Fiducial table (not set: the project's)"), fileFilter="CSV files (*.csv)",
            optional=True, createByDefault=False))
        self.addOutput(QgsProcessingOutputFile("TABLE", self.tr("The fiducial table written")))
        self.addOutput(QgsProcessingOutputNumber("N_MARKS", self.tr("marks measured")))
        self.addOutput(QgsProcessingOutputNumber("N_FLAGGED", self.tr("marks flagged")))
        self.addOutput(QgsProcessingOutputNumber("MAX_RMS_UM", self.tr("largest RMS of a photo's fit (µm)")))

    def processAlgorithm(self, parameters, context, feedback):  # noqa: N802 - QGIS API name
        template_file = self.parameterAsFile(parameters, self.TEMPLATE_FILE, context)
        res_um = self.parameterAsDouble(parameters, self.SCAN_RESOLUTION_UM, context)
        out = self.parameterAsFileOutput(parameters, self.OUT_TABLE, context) or None
        click = None
        text = self.parameterAsString(parameters, self.TEMPLATE_FROM, context).strip()
        if text:
            try:
                click = module("measure").template_click(text)
            except AerotriError as exc:
                raise QgsProcessingException(str(exc)) from exc
        request = module("measure").FiducialRequest(
            project=self.parameterAsFile(parameters, self.PROJECT, context),
            template=template_file or enum_value(self, parameters, self.TEMPLATE, context, TEMPLATES),
            template_from=click,
            mark_size_mm=self.parameterAsDouble(parameters, self.MARK_SIZE_MM, context),
            threshold_um=self.parameterAsDouble(parameters, self.THRESHOLD_UM, context),
            scan_resolution_um=res_um if res_um > 0 else None,
            orientation=enum_value(self, parameters, self.ORIENTATION, context, ORIENTATIONS),
            backend=enum_value(self, parameters, self.BACKEND, context, BACKENDS),
            out_table=out, progress=progress_of(feedback), cancel=feedback.isCanceled)
        try:
            result = module("measure").measure_fiducials(request)
        except AerotriError as exc:
            raise QgsProcessingException(str(exc)) from exc
        for t in result.templates:
            feedback.pushInfo(f"marks {', '.join(t.marks)} ({t.kind}): {t.source}"
                              + (f", agreement {t.score:.2f} with its kind" if t.score == t.score else ""))
        for p in result.photos:
            feedback.pushInfo(f"photo {p.photo}: scan {p.orientation} ({p.orientation_from}), "
                              f"{p.resolution_um:.3f} µm/px, RMS {p.rms_um:.2f} µm")
            if p.orientation_from != "marks":
                feedback.pushInfo(f"  orientation {p.orientation}: {p.orientation_note}")
        for photo, mark, r in result.flagged:
            feedback.pushInfo(f"warning: photo {photo} mark {mark}: residual {r:.1f} µm")
        return {"TABLE": str(result.table_path), "N_MARKS": sum(len(p.marks) for p in result.photos),
                "N_FLAGGED": len(result.flagged), "MAX_RMS_UM": max((p.rms_um for p in result.photos), default=0.0),
                self.OUT_TABLE: str(result.table_path)}
