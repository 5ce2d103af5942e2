"""``aerotri:orthorectify``: orthophotos and a mosaic from a solved project (issue 12).

A thin shell over ``aerotri_core.ortho.orthorectify``, as ``python -m aerotri_core ortho`` is.
"""

from __future__ import annotations

import os
import re
import tempfile
from typing import Any

from qgis.core import (
    QgsProcessing,
    QgsProcessingContext,
    QgsProcessingException,
    QgsProcessingOutputMultipleLayers,
    QgsProcessingOutputNumber,
    QgsProcessingOutputRasterLayer,
    QgsProcessingOutputVectorLayer,
    QgsProcessingParameterBoolean,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFile,
    QgsProcessingParameterFolderDestination,
    QgsProcessingParameterNumber,
    QgsProcessingParameterRasterLayer,
    QgsProcessingParameterString,
    QgsProcessingUtils,
)

from ..core import AerotriError, load_document, missing_dependency, module
from ..qgis_io.outputs import OutputPlacer
from ..qgis_io.project_link import current_project_here, run_folder_here
from .base import AerotriAlgorithm

RESAMPLING = ["bilinear", "cubic"]
COMPRESS = ["deflate", "jpeg"]


class OrthorectifyAlgorithm(AerotriAlgorithm):
    """Per-photo orthophotos and/or a mosaic (GeoTIFF) with seamlines, added to the map."""

    PROJECT = "PROJECT"
    SOLUTION = "SOLUTION"
    DEM = "DEM"
    HEIGHT = "HEIGHT"
    GSD = "GSD"
    RESAMPLING = "RESAMPLING"
    PHOTOS = "PHOTOS"
    MOSAIC = "MOSAIC"
    PER_PHOTO = "PER_PHOTO"
    BALANCE = "BALANCE"
    FIDUCIAL_MASK_MM = "FIDUCIAL_MASK_MM"
    EDGE_MASK_MM = "EDGE_MASK_MM"
    COMPRESS = "COMPRESS"
    JPEG_QUALITY = "JPEG_QUALITY"
    DEFLATE_LEVEL = "DEFLATE_LEVEL"
    MAX_PIXELS = "MAX_PIXELS"
    THREADS = "THREADS"
    OUTPUT_FOLDER = "OUTPUT_FOLDER"
    OUTPUT_MOSAIC = "OUTPUT_MOSAIC"
    OUTPUT_SEAMLINES = "OUTPUT_SEAMLINES"
    OUTPUT_PHOTOS = "OUTPUT_PHOTOS"

    def name(self) -> str:
        return "orthorectify"

    def displayName(self) -> str:  # noqa: N802 - QGIS API name
        return self.tr("Orthorectify the photos of a solved project")

    def shortHelpString(self) -> str:  # noqa: N802 - QGIS API name
        return self.tr(
            "Orthophotos from the scans of a solved project, as <code>python -m aerotri_core ortho</code> makes "
            "them: each output pixel's ground position (from the DEM) is projected through the solved camera, "
            "the same collinearity, refraction, lens distortion and inverse interior orientation the solver "
            "uses, into the scan (<code>[photos] images</code>) and resampled there.<br><br>"
            "<b>PROJECT</b>: the project file. <b>SOLUTION</b>: a run folder (the command line's <code>--out</code> "
            "or <b>OUTPUT_FOLDER</b> of aerotri:triangulate).<br>"
            "<b>DEM</b>: a raster layer in any CRS (a file GDAL reads); or <b>HEIGHT</b>, a constant height; "
            "neither: a TIN through the solution's ground points.<br>"
            "<b>GSD</b>: output pixel (m); 0 = a scan pixel on the ground. <b>RESAMPLING</b>: 0 bilinear, 1 cubic.<br>"
            "<b>PHOTOS</b>: photo ids (comma or space separated); empty = all.<br>"
            "<b>MOSAIC</b>: mosaic.tif (each pixel from the photo whose nadir is nearest) and seamlines; "
            "<b>PER_PHOTO</b>: ortho_{photo}.tif each; <b>BALANCE</b>: gain balancing in the mosaic.<br>"
            "<b>FIDUCIAL_MASK_MM</b>: radius left out around each fiducial mark (0: none); <b>EDGE_MASK_MM</b>: "
            "width left out inside the format edge.<br>"
            "<b>COMPRESS</b>: 0 DEFLATE (lossless), 1 JPEG (8-bit scans, YCbCr for RGB; <b>JPEG_QUALITY</b>); "
            "<b>DEFLATE_LEVEL</b> 1-12 (1: the fastest, a few per cent larger files). "
            "<b>MAX_PIXELS</b>: the most pixels the rasters may hold (0: 16 × the scans', at least 10⁹). "
            "<b>THREADS</b>: 0 = one per core.<br>"
            "Outputs: GeoTIFF in the project CRS, tiled, compressed, with overviews and an alpha band (JPEG: "
            "an internal mask)."
        )

    def initAlgorithm(self, config=None) -> None:  # noqa: N802 - QGIS API name
        self.add_project_parameter()
        self.addParameter(QgsProcessingParameterFile(
            self.SOLUTION, self.tr("Solution folder (a run's outputs, e.g. aerotri:triangulate OUTPUT_FOLDER)"),
            behavior=QgsProcessingParameterFile.Folder, defaultValue=run_folder_here()))
        self.addParameter(QgsProcessingParameterRasterLayer(self.DEM, self.tr("DEM"), optional=True))
        self.addParameter(QgsProcessingParameterNumber(
            self.HEIGHT, self.tr("Constant height (m) when there is no DEM"), QgsProcessingParameterNumber.Double,
            optional=True))
        self.addParameter(QgsProcessingParameterNumber(
            self.GSD, self.tr("Output pixel size (m; 0 = from the scan resolution and the photo scale)"),
            QgsProcessingParameterNumber.Double, defaultValue=0.0, minValue=0.0))
        self.addParameter(QgsProcessingParameterEnum(self.RESAMPLING, self.tr("Resampling"), options=RESAMPLING,
                                                     defaultValue=0))
        self.addParameter(QgsProcessingParameterString(self.PHOTOS, self.tr("Photos (empty: all)"), optional=True))
        self.addParameter(QgsProcessingParameterBoolean(self.MOSAIC, self.tr("Mosaic"), defaultValue=True))
        self.addParameter(QgsProcessingParameterBoolean(self.PER_PHOTO, self.tr("One orthophoto per photo"),
                                                        defaultValue=False))
        self.addParameter(QgsProcessingParameterBoolean(self.BALANCE, self.tr("Gain balancing (mosaic)"),
                                                        defaultValue=False))
        self.addParameter(QgsProcessingParameterNumber(
            self.FIDUCIAL_MASK_MM, self.tr("Radius masked around the fiducial marks (mm)"),
            QgsProcessingParameterNumber.Double, defaultValue=4.0, minValue=0.0))
        self.addParameter(QgsProcessingParameterNumber(
            self.EDGE_MASK_MM, self.tr("Width masked inside the format edge (mm)"), QgsProcessingParameterNumber.Double,
            defaultValue=1.0, minValue=0.0))
        self.addParameter(QgsProcessingParameterEnum(self.COMPRESS, self.tr("Compression"), options=COMPRESS,
                                                     defaultValue=0))
        self.addParameter(QgsProcessingParameterNumber(
            self.JPEG_QUALITY, self.tr("JPEG quality (1-100)"), QgsProcessingParameterNumber.Integer,
            defaultValue=90, minValue=1, maxValue=100))
        self.addParameter(QgsProcessingParameterNumber(
            self.DEFLATE_LEVEL, self.tr("DEFLATE level (1 = fastest, 12 = smallest)"),
            QgsProcessingParameterNumber.Integer, defaultValue=1, minValue=1, maxValue=12))
        self.addParameter(QgsProcessingParameterNumber(
            self.MAX_PIXELS, self.tr("Most pixels of the output (0 = 16 × the scans', at least 1e9)"),
            QgsProcessingParameterNumber.Double, defaultValue=0.0, minValue=0.0))
        self.addParameter(QgsProcessingParameterNumber(
            self.THREADS, self.tr("Threads (0 = one per core)"), QgsProcessingParameterNumber.Integer,
            defaultValue=0, minValue=0))
        linked = current_project_here()
        self.addParameter(QgsProcessingParameterFolderDestination(
            self.OUTPUT_FOLDER, self.tr("Output folder"),
            # beside the QGIS project's aerotri project: Processing's temporary folder goes when QGIS closes, and
            # the reopened QGIS project would miss its mosaic
            defaultValue=os.path.join(os.path.dirname(linked), "ortho") if linked else None))
        self.addOutput(QgsProcessingOutputRasterLayer(self.OUTPUT_MOSAIC, self.tr("Mosaic")))
        self.addOutput(QgsProcessingOutputVectorLayer(self.OUTPUT_SEAMLINES, self.tr("Seamlines"),
                                                      QgsProcessing.TypeVectorPolygon))
        self.addOutput(QgsProcessingOutputMultipleLayers(self.OUTPUT_PHOTOS, self.tr("Orthophotos of the photos")))
        self.addOutput(QgsProcessingOutputNumber("GSD_M", self.tr("Output pixel size (m)")))

    def processAlgorithm(self, parameters, context, feedback) -> dict[str, Any]:  # noqa: N802 - QGIS API name
        try:
            ortho = module("ortho")
            OrthoRequest, orthorectify = ortho.OrthoRequest, ortho.orthorectify  # noqa: N806
        except ImportError as exc:
            raise QgsProcessingException(missing_dependency(exc)) from exc
        dem_layer = self.parameterAsRasterLayer(parameters, self.DEM, context)
        dem = None
        if dem_layer is not None:
            dem = dem_layer.source().split("|")[0]
            if not os.path.isfile(dem):
                raise QgsProcessingException(f"DEM: the layer {dem_layer.name()!r} is not a file GDAL reads ({dem})")
        height = parameters.get(self.HEIGHT)
        height = None if height in (None, "") else self.parameterAsDouble(parameters, self.HEIGHT, context)
        gsd = self.parameterAsDouble(parameters, self.GSD, context) or None
        photos = [p for p in re.split(r"[,\s]+", self.parameterAsString(parameters, self.PHOTOS, context) or "")
                  if p]
        out = self.parameterAsString(parameters, self.OUTPUT_FOLDER, context) or tempfile.mkdtemp(prefix="aerotri_")
        project_file = self.parameterAsFile(parameters, self.PROJECT, context)
        try:
            name = str(load_document(project_file).get("project", {}).get("name") or "")
        except AerotriError:
            name = ""
        request = OrthoRequest(
            project=project_file,
            solution=self.parameterAsFile(parameters, self.SOLUTION, context), out_dir=out, dem=dem,
            height_m=height, gsd_m=gsd, photos=photos or None,
            per_photo=self.parameterAsBool(parameters, self.PER_PHOTO, context),
            mosaic=self.parameterAsBool(parameters, self.MOSAIC, context),
            balance=self.parameterAsBool(parameters, self.BALANCE, context),
            resampling=RESAMPLING[self.parameterAsEnum(parameters, self.RESAMPLING, context)],
            fiducial_mask_mm=self.parameterAsDouble(parameters, self.FIDUCIAL_MASK_MM, context),
            edge_mask_mm=self.parameterAsDouble(parameters, self.EDGE_MASK_MM, context),
            compress=COMPRESS[self.parameterAsEnum(parameters, self.COMPRESS, context)],
            jpeg_quality=self.parameterAsInt(parameters, self.JPEG_QUALITY, context),
            deflate_level=self.parameterAsInt(parameters, self.DEFLATE_LEVEL, context),
            max_pixels=self.parameterAsDouble(parameters, self.MAX_PIXELS, context) or None,
            threads=self.parameterAsInt(parameters, self.THREADS, context))
        last = {"message": None}

        def progress(fraction: float, message: str) -> None:
            feedback.setProgress(100.0 * max(0.0, min(1.0, fraction)))
            if message != last["message"]:
                last["message"] = message
                feedback.pushInfo(message)

        try:
            res = orthorectify(request, progress=progress, cancel=feedback.isCanceled)
        except AerotriError as exc:
            raise QgsProcessingException(str(exc)) from exc
        feedback.pushInfo(f"GSD {res.gsd_m:g} m; surface: {res.surface}")
        for w in res.warnings:
            feedback.pushInfo(f"warning: {w}")
        results: dict[str, Any] = {self.OUTPUT_FOLDER: out, "GSD_M": res.gsd_m,
                                   self.OUTPUT_PHOTOS: [str(p) for p in res.photo_rasters.values()]}
        project = context.project()
        raster, vector = QgsProcessingUtils.LayerHint.Raster, QgsProcessingUtils.LayerHint.Vector
        loads = [(str(p), f"ortho {photo}", self.OUTPUT_PHOTOS, raster, "ortho", f"ortho {photo}")
                 for photo, p in res.photo_rasters.items()]
        if res.mosaic is not None:
            results[self.OUTPUT_MOSAIC] = str(res.mosaic)
            results[self.OUTPUT_SEAMLINES] = str(res.seamlines)
            loads += [(str(res.mosaic), "orthophoto mosaic", self.OUTPUT_MOSAIC, raster, "mosaic", "mosaic"),
                      (str(res.seamlines), "seamlines", self.OUTPUT_SEAMLINES, vector, "seamlines", "seamlines")]
        group_name = name or os.path.splitext(os.path.basename(project_file))[0]
        for path, layer_name, output, hint, kind, key in loads:
            # the hint: a GeoTIFF is not first tried as a vector ("[OGR] Cannot open …/mosaic.tif" in the log)
            details = QgsProcessingContext.LayerDetails(layer_name, project, output, hint)
            details.setPostProcessor(OutputPlacer.create(kind, key, os.path.abspath(project_file), group_name))
            context.addLayerToLoadOnCompletion(path, details)
        self.linked = (os.path.abspath(project_file), None)
        return results
