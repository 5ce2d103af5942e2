"""``aerotri:dem``: a DEM from the solved stereo models of a project (issue 25).

A thin shell over ``aerotri_core.dem.make_dem``, as ``python -m aerotri_core dem`` is.
"""

from __future__ import annotations

import json
import os
import tempfile
from typing import Any

from qgis.core import (
    QgsProcessingContext,
    QgsProcessingException,
    QgsProcessingOutputFile,
    QgsProcessingOutputNumber,
    QgsProcessingOutputRasterLayer,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFile,
    QgsProcessingParameterFolderDestination,
    QgsProcessingParameterNumber,
    QgsProcessingParameterRasterLayer,
    QgsProcessingParameterString,
)

from ..core import AerotriError, missing_dependency, module
from ..qgis_io.styles import RasterStylePostProcessor
from .base import AerotriAlgorithm

METHODS = ["sgm", "ncc"]  # values of the core's method, not translated
FILLS = ["none", "interpolate", "dem"]


class DemAlgorithm(AerotriAlgorithm):
    """dem.tif, dem_sigma.tif, dem_count.tif (GeoTIFF), dem.json and dem.html; the DEM and its σ
    added to the map (a hillshade, σ in viridis)."""

    PROJECT = "PROJECT"
    SOLUTION = "SOLUTION"
    GSD = "GSD"
    MODELS = "MODELS"
    METHOD = "METHOD"
    FILL = "FILL"
    FILL_DEM = "FILL_DEM"
    OUTPUT_FOLDER = "OUTPUT_FOLDER"
    OUTPUT_DEM = "OUTPUT_DEM"
    OUTPUT_SIGMA = "OUTPUT_SIGMA"
    OUTPUT_COUNT = "OUTPUT_COUNT"
    OUTPUT_REPORT = "OUTPUT_REPORT"

    def name(self) -> str:
        return "dem"

    def displayName(self) -> str:  # noqa: N802 - QGIS API name
        return self.tr("DEM from the solved stereo models")

    def shortHelpString(self) -> str:  # noqa: N802 - QGIS API name
        return self.tr(
            "The terrain as the photos saw it, as <code>python -m aerotri_core dem</code> makes it: every stereo "
            "model (successive photos of a strip, and across strips where they overlap) is resampled into "
            "epipolar geometry through the solved orientation and the solver's own image chain, matched densely "
            "(OpenCV's semi-global matching, or correlation in numpy), checked left against right, refined by "
            "least-squares matching, and every match intersected with its standard deviation; the heights of "
            "all models are fused on the grid (median, outliers by the MAD rejected).<br><br>"
            "<b>PROJECT</b>: the project file (<code>[photos] images</code> gives the scans). <b>SOLUTION</b>: a "
            "run folder (the command line's <code>--out</code> or <b>OUTPUT_FOLDER</b> of aerotri:triangulate).<br>"
            "<b>GSD</b>: the DEM's cell (m); 0 = twice a scan pixel on the ground.<br>"
            "<b>MODELS</b>: empty = automatic, or LEFT-RIGHT photo pairs, comma separated. <b>METHOD</b>: 0 sgm, "
            "1 ncc.<br><b>FILL</b>: 0 holes stay empty, 1 interpolated, 2 from <b>FILL_DEM</b>.<br>"
            "Outputs: dem.tif, dem_sigma.tif (σ of each cell), dem_count.tif (matches per cell), dem.json and "
            "dem.html (the report) in <b>OUTPUT_FOLDER</b>; GeoTIFF in the project CRS, tiled, compressed, with "
            "overviews. <code>aerotri:orthorectify</code> takes dem.tif as its DEM."
        )

    def initAlgorithm(self, config=None) -> None:  # noqa: N802 - QGIS API name
        self.addParameter(QgsProcessingParameterFile(
            self.PROJECT, self.tr("Project file (TOML)"), behavior=QgsProcessingParameterFile.File,
            fileFilter=self.tr("aerotri project (*.toml);;All files (*.*)")))
        self.addParameter(QgsProcessingParameterFile(
            self.SOLUTION, self.tr("Solution folder (a run's outputs, e.g. aerotri:triangulate OUTPUT_FOLDER)"),
            behavior=QgsProcessingParameterFile.Folder))
        self.addParameter(QgsProcessingParameterNumber(
            self.GSD, self.tr("DEM cell size (m; 0 = twice a scan pixel on the ground)"),
            QgsProcessingParameterNumber.Double, defaultValue=0.0, minValue=0.0))
        self.addParameter(QgsProcessingParameterString(
            self.MODELS, self.tr("Stereo models (empty: automatic; else LEFT-RIGHT pairs, comma separated)"),
            optional=True))
        self.addParameter(QgsProcessingParameterEnum(self.METHOD, self.tr("Matching"), options=METHODS,
                                                     defaultValue=0))
        self.addParameter(QgsProcessingParameterEnum(self.FILL, self.tr("Holes"), options=FILLS, defaultValue=0))
        self.addParameter(QgsProcessingParameterRasterLayer(self.FILL_DEM, self.tr("DEM that fills the holes"),
                                                            optional=True))
        self.addParameter(QgsProcessingParameterFolderDestination(self.OUTPUT_FOLDER, self.tr("Output folder")))
        self.addOutput(QgsProcessingOutputRasterLayer(self.OUTPUT_DEM, self.tr("DEM")))
        self.addOutput(QgsProcessingOutputRasterLayer(self.OUTPUT_SIGMA, self.tr("DEM σ (m)")))
        self.addOutput(QgsProcessingOutputRasterLayer(self.OUTPUT_COUNT, self.tr("Matches per cell")))
        self.addOutput(QgsProcessingOutputFile(self.OUTPUT_REPORT, self.tr("Report (dem.html)")))
        self.addOutput(QgsProcessingOutputNumber("GSD_M", self.tr("DEM cell size (m)")))
        self.addOutput(QgsProcessingOutputNumber("COVERAGE", self.tr("Share of the stereo area with heights")))
        self.addOutput(QgsProcessingOutputNumber("SIGMA_MEDIAN_M", self.tr("Median σ of the heights (m)")))

    def processAlgorithm(self, parameters, context, feedback) -> dict[str, Any]:  # noqa: N802 - QGIS API name
        try:
            dem = module("dem")
            DemRequest, make_dem = dem.DemRequest, dem.make_dem  # noqa: N806
        except ImportError as exc:
            raise QgsProcessingException(missing_dependency(exc)) from exc
        fill_kind = FILLS[self.parameterAsEnum(parameters, self.FILL, context)]
        fill = None
        if fill_kind == "interpolate":
            fill = "interpolate"
        elif fill_kind == "dem":
            layer = self.parameterAsRasterLayer(parameters, self.FILL_DEM, context)
            if layer is None:
                raise QgsProcessingException(self.tr("FILL = dem needs FILL_DEM, a raster layer"))
            fill = layer.source().split("|")[0]
            if not os.path.isfile(fill):
                raise QgsProcessingException(self.tr("FILL_DEM: the layer {name!r} is not a file GDAL reads "
                                                     "({path})").format(name=layer.name(), path=fill))
        gsd = self.parameterAsDouble(parameters, self.GSD, context) or None
        models = (self.parameterAsString(parameters, self.MODELS, context) or "").strip() or "auto"
        out = self.parameterAsString(parameters, self.OUTPUT_FOLDER, context) or tempfile.mkdtemp(prefix="aerotri_")
        request = DemRequest(project=self.parameterAsFile(parameters, self.PROJECT, context),
                             solution=self.parameterAsFile(parameters, self.SOLUTION, context), out_dir=out,
                             gsd_m=gsd, models=models,
                             method=METHODS[self.parameterAsEnum(parameters, self.METHOD, context)], fill=fill)
        last = {"message": None}

        def progress(fraction: float, message: str) -> None:
            feedback.setProgress(100.0 * max(0.0, min(1.0, fraction)))
            if message != last["message"]:
                last["message"] = message
                feedback.pushInfo(message)

        try:
            res = make_dem(request, progress=progress, cancel=feedback.isCanceled)
        except AerotriError as exc:
            raise QgsProcessingException(str(exc)) from exc
        feedback.pushInfo(self.tr("GSD {gsd:g} m; {n} model(s); coverage {coverage:.1%} of the stereo area; median "
                                  "σ {sigma:.3g} m").format(gsd=res.gsd_m, n=len(res.models), coverage=res.coverage,
                                                            sigma=res.sigma_median_m))
        for w in res.warnings:
            feedback.pushInfo(self.tr("warning: {warning}").format(warning=w))
        summary = json.loads(res.report.read_text(encoding="utf-8"))
        z_factor = (summary.get("relief") or {}).get("exaggeration")
        ramp_max = (summary.get("accuracy") or {}).get("sigma_p98_m")
        project = context.project()
        for path, name, output, post in (
                (res.dem, self.tr("DEM"), self.OUTPUT_DEM, RasterStylePostProcessor.create("dem", z_factor=z_factor)),
                (res.sigma, self.tr("DEM σ"), self.OUTPUT_SIGMA,
                 RasterStylePostProcessor.create("dem_sigma", ramp_max=ramp_max))):
            details = QgsProcessingContext.LayerDetails(name, project, output)
            details.setPostProcessor(post)
            context.addLayerToLoadOnCompletion(str(path), details)
        return {self.OUTPUT_FOLDER: out, self.OUTPUT_DEM: str(res.dem), self.OUTPUT_SIGMA: str(res.sigma),
                self.OUTPUT_COUNT: str(res.count), self.OUTPUT_REPORT: str(res.html), "GSD_M": res.gsd_m,
                "COVERAGE": res.coverage, "SIGMA_MEDIAN_M": res.sigma_median_m}
