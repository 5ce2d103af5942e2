"""``aerotri:control_from_reference``: ground control from a modern orthophoto and a DEM
(``aerotri measure control``, docs/format.md §10.7).

A thin shell over ``aerotri_core.georef.control_from_reference``. The reference is any raster
layer: a file GDAL reads is given to the core as it is (any CRS: the core reprojects it); any
other layer QGIS draws — a WMS or XYZ basemap — is rendered through its provider into a GeoTIFF
in the project CRS over the block's extent (``georef.reference_extent``) at ``REFERENCE_GSD``
(0: the scans' ground pixel, what the matching needs), then given to the core. The automatic
control comes back as a point layer (kept and rejected styled apart: ``control_auto.qml``).
"""

from __future__ import annotations

import math
import os
import tempfile
from typing import Any

from qgis.core import (
    QgsFeature,
    QgsFeatureSink,
    QgsField,
    QgsFields,
    QgsGeometry,
    QgsPoint,
    QgsProcessing,
    QgsProcessingException,
    QgsProcessingOutputFile,
    QgsProcessingOutputNumber,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFeatureSink,
    QgsProcessingParameterFileDestination,
    QgsProcessingParameterNumber,
    QgsProcessingParameterRasterLayer,
    QgsRasterFileWriter,
    QgsRasterPipe,
    QgsRasterProjector,
    QgsRectangle,
    QgsWkbTypes,
)
from qgis.PyQt.QtCore import QVariant

from ..core import AerotriError, missing_dependency, module
from ..qgis_io.layers import solution_crs
from ..qgis_io.styles import StylePostProcessor, style_qml
from .base import AerotriAlgorithm
from .measure_fiducials import BACKENDS, enum_value, progress_of

MAX_RENDER_PX = 20000  # a side of a rendered reference; beyond, the GSD asked for is too fine for the block


class ControlFromReferenceAlgorithm(AerotriAlgorithm):
    """Control points from a reference orthophoto and a DEM, written into the project's tables."""

    REFERENCE = "REFERENCE"
    DEM = "DEM"
    PER_PHOTO = "PER_PHOTO"
    REFERENCE_SIGMA_M = "REFERENCE_SIGMA_M"
    DEM_SIGMA_M = "DEM_SIGMA_M"
    REFERENCE_GSD = "REFERENCE_GSD"
    BACKEND = "BACKEND"
    OUT_CONTROL = "OUT_CONTROL"
    OUT_TABLE = "OUT_TABLE"
    OUTPUT = "OUTPUT"

    def name(self) -> str:
        return "control_from_reference"

    def displayName(self) -> str:  # noqa: N802 - QGIS API name
        return self.tr("Control points from a reference orthophoto and a DEM")

    def shortHelpString(self) -> str:  # noqa: N802 - QGIS API name
        return self.tr(
            "Georeferences photos that have no surveyed control, as <code>aerotri measure control</code> does: "
            "orthophotos of the approximate block (the photos file's positions with their sigmas, levelled by a "
            "prior and scaled on the DEM) are matched to the reference by the correlation of gradient directions, "
            "coarse to fine (SIFT as a second opinion where OpenCV is installed); each match is cast back into "
            "its scan and refined there by least-squares matching; E, N come from the reference, H from the DEM. "
            "Matches on changed ground are rejected by RANSAC per photo and by the bundle's data snooping; the "
            "rounds repeat on the improved solution until nothing changes.<br><br>"
            "<b>REFERENCE</b>: any raster layer — a GeoTIFF (any CRS), or a basemap (WMS, XYZ), which is rendered "
            "for the block's extent at <b>REFERENCE_GSD</b> (m; 0 = the scans' pixel on the ground).<br>"
            "<b>DEM</b>: a raster layer (a file GDAL reads, any CRS).<br>"
            "<b>REFERENCE_SIGMA_M</b>, <b>DEM_SIGMA_M</b>: their accuracies (0 = one reference pixel, 2 m).<br>"
            "<b>OUT_CONTROL</b>, <b>OUT_TABLE</b>: the tables to write (not set: the project's). Rows already there "
            "are kept; rows of an earlier run (<code>source = auto</code>) are replaced.<br>"
            "<b>OUTPUT</b>: the automatic control as points, kept and rejected styled apart, with the reason of "
            "each rejection."
        )

    def initAlgorithm(self, config=None) -> None:  # noqa: N802 - QGIS API name
        self.add_project_parameter()
        self.addParameter(QgsProcessingParameterRasterLayer(self.REFERENCE, self.tr("Reference orthophoto")))
        self.addParameter(QgsProcessingParameterRasterLayer(self.DEM, self.tr("DEM")))
        self.addParameter(QgsProcessingParameterNumber(self.PER_PHOTO, self.tr("Candidate points per photo (≥ 4)"),
                                                       QgsProcessingParameterNumber.Integer, 30, minValue=4))
        self.addParameter(QgsProcessingParameterNumber(
            self.REFERENCE_SIGMA_M, self.tr("Accuracy of the reference, E and N (m; 0 = one of its pixels)"),
            QgsProcessingParameterNumber.Double, 0.0, minValue=0.0))
        self.addParameter(QgsProcessingParameterNumber(
            self.DEM_SIGMA_M, self.tr("Accuracy of the DEM (m; 0 = 2 m)"), QgsProcessingParameterNumber.Double, 0.0,
            minValue=0.0))
        self.addParameter(QgsProcessingParameterNumber(
            self.REFERENCE_GSD, self.tr("Pixel of a rendered basemap (m; 0 = the scans' pixel on the ground)"),
            QgsProcessingParameterNumber.Double, 0.0, minValue=0.0))
        self.addParameter(QgsProcessingParameterEnum(self.BACKEND, self.tr("Matching backend"), options=BACKENDS,
                                                     defaultValue=0))
        self.addParameter(QgsProcessingParameterFileDestination(
            self.OUT_CONTROL, self.tr("Control table (not set: the project's)"), fileFilter="CSV files (*.csv)",
            optional=True, createByDefault=False))
        self.addParameter(QgsProcessingParameterFileDestination(
            self.OUT_TABLE, self.tr("Image-point table (not set: the project's)"), fileFilter="CSV files (*.csv)",
            optional=True, createByDefault=False))
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.OUTPUT, self.tr("Automatic control"), QgsProcessing.TypeVectorPoint))
        self.addOutput(QgsProcessingOutputFile("CONTROL_TABLE", self.tr("The control table written")))
        self.addOutput(QgsProcessingOutputFile("IMAGE_TABLE", self.tr("The image-point table written")))
        self.addOutput(QgsProcessingOutputNumber("N_KEPT", self.tr("control points kept")))
        self.addOutput(QgsProcessingOutputNumber("N_REJECTED", self.tr("control points rejected")))
        self.addOutput(QgsProcessingOutputNumber("MIN_KEPT_PER_PHOTO", self.tr("fewest kept on a photo")))

    # --- the reference layer as a file -------------------------------------------------
    def reference_file(self, layer, project_file: str, gsd_m: float, crs, context, feedback) -> str:
        """A file GDAL reads as it is; any other layer rendered into a GeoTIFF in the project CRS."""
        path = layer.source().split("|")[0]
        if layer.providerType() == "gdal" and os.path.isfile(path):
            return path
        georef = module("georef")
        e0, n0, e1, n1 = georef.reference_extent(project_file)
        if not gsd_m:
            gsd_m = georef.scan_ground_pixel_m(project_file)
        cols, rows = int(math.ceil((e1 - e0) / gsd_m)), int(math.ceil((n1 - n0) / gsd_m))
        if max(cols, rows) > MAX_RENDER_PX:
            raise QgsProcessingException(self.tr(
                "REFERENCE_GSD: {gsd} m gives {cols} × {rows} pixels over the block; give a coarser pixel").format(
                gsd=gsd_m, cols=cols, rows=rows))
        extent = QgsRectangle(e0, n0, e0 + cols * gsd_m, n0 + rows * gsd_m)
        out = os.path.join(tempfile.mkdtemp(prefix="aerotri_reference_"), "reference.tif")
        provider = layer.dataProvider().clone()
        pipe = QgsRasterPipe()
        if not pipe.set(provider):
            raise QgsProcessingException(self.tr("the reference layer {name!r} cannot be read").format(
                name=layer.name()))
        if layer.crs() != crs:
            projector = QgsRasterProjector()
            projector.setCrs(layer.crs(), crs, context.transformContext())
            pipe.insert(2, projector)
        feedback.pushInfo(self.tr("rendering the reference {name!r}: {cols} × {rows} px of {gsd} m").format(
            name=layer.name(), cols=cols, rows=rows, gsd=gsd_m))
        writer = QgsRasterFileWriter(out)
        error = writer.writeRaster(pipe, cols, rows, extent, crs, context.transformContext())
        if error != QgsRasterFileWriter.NoError or not os.path.isfile(out):
            raise QgsProcessingException(self.tr("the reference layer {name!r} could not be rendered (error {code})")
                                         .format(name=layer.name(), code=int(error)))
        return out

    def processAlgorithm(self, parameters, context, feedback) -> dict[str, Any]:  # noqa: N802 - QGIS API name
        try:
            georef = module("georef")
        except ImportError as exc:
            raise QgsProcessingException(missing_dependency(exc)) from exc
        project_file = self.parameterAsFile(parameters, self.PROJECT, context)
        reference = self.parameterAsRasterLayer(parameters, self.REFERENCE, context)
        dem = self.parameterAsRasterLayer(parameters, self.DEM, context)
        if reference is None or dem is None:
            raise QgsProcessingException(self.tr("REFERENCE and DEM must be raster layers"))
        dem_path = dem.source().split("|")[0]
        if not os.path.isfile(dem_path):
            raise QgsProcessingException(self.tr("DEM: the layer {name!r} is not a file GDAL reads ({path})").format(
                name=dem.name(), path=dem_path))
        try:
            project = module("project").read_project(project_file)
            crs = solution_crs(project.crs)
            if not crs.isValid():
                raise QgsProcessingException(self.tr("the project CRS {crs!r} is not one QGIS reads").format(
                    crs=project.crs))
            reference_path = self.reference_file(reference, project_file,
                                                 self.parameterAsDouble(parameters, self.REFERENCE_GSD, context),
                                                 crs, context, feedback)
            ref_sigma = self.parameterAsDouble(parameters, self.REFERENCE_SIGMA_M, context) or None
            dem_sigma = self.parameterAsDouble(parameters, self.DEM_SIGMA_M, context) or None
            request = georef.ControlRequest(
                project=project_file, reference=reference_path, dem=dem_path,
                per_photo=self.parameterAsInt(parameters, self.PER_PHOTO, context),
                reference_sigma_m=ref_sigma, dem_sigma_m=dem_sigma,
                out_control=self.parameterAsFileOutput(parameters, self.OUT_CONTROL, context) or None,
                out_table=self.parameterAsFileOutput(parameters, self.OUT_TABLE, context) or None,
                backend=enum_value(self, parameters, self.BACKEND, context, BACKENDS),
                progress=progress_of(feedback), cancel=feedback.isCanceled)
            result = georef.control_from_reference(request)
        except AerotriError as exc:
            raise QgsProcessingException(str(exc)) from exc
        feedback.pushInfo(result.levelling)
        for s in result.per_photo.values():
            feedback.pushInfo(self.tr("photo {photo}: {c} candidates, {f} found, {k} kept, {r} rejected").format(
                photo=s.photo, c=s.candidates, f=s.found, k=s.kept, r=s.rejected))
        for w in result.warnings:
            feedback.pushInfo(self.tr("warning: {warning}").format(warning=w))
        dest = self._write_points(result.points, parameters, context, crs, feedback)
        kept = sum(1 for p in result.points if p.use)
        return {self.OUTPUT: dest, "CONTROL_TABLE": str(result.control_path), "IMAGE_TABLE": str(result.table_path),
                "N_KEPT": kept, "N_REJECTED": len(result.points) - kept,
                "MIN_KEPT_PER_PHOTO": min((s.kept for s in result.per_photo.values()), default=0)}

    def _write_points(self, points, parameters, context, crs, feedback) -> str:
        fields = QgsFields()
        for name, kind in (("point", QVariant.String), ("E", QVariant.Double), ("N", QVariant.Double),
                           ("H", QVariant.Double), ("sigma_E", QVariant.Double), ("sigma_N", QVariant.Double),
                           ("sigma_H", QVariant.Double), ("use", QVariant.Int), ("reason", QVariant.String),
                           ("photos", QVariant.String), ("n_photos", QVariant.Int)):
            fields.append(QgsField(name, kind))
        sink, dest_id = self.parameterAsSink(parameters, self.OUTPUT, context, fields, QgsWkbTypes.PointZ, crs)
        if sink is None:
            raise QgsProcessingException(self.invalidSinkError(parameters, self.OUTPUT))
        for p in points:
            feat = QgsFeature(fields)
            used = sorted(ph for ph, o in p.observations.items() if o.use)
            feat.setAttributes([p.point, float(p.enh[0]), float(p.enh[1]), float(p.enh[2]), float(p.sigma_m[0]),
                                float(p.sigma_m[1]), float(p.sigma_m[2]), 1 if p.use else 0, p.reason,
                                " ".join(used if p.use else sorted(p.observations)), len(used) if p.use else 0])
            feat.setGeometry(QgsGeometry(QgsPoint(float(p.enh[0]), float(p.enh[1]), float(p.enh[2]))))
            if not sink.addFeature(feat, QgsFeatureSink.FastInsert):
                raise QgsProcessingException(self.writeFeatureError(sink, parameters, self.OUTPUT))
        present = {"1" if p.use else "0" for p in points}
        del sink  # closes a file output before its style is written into it
        if context.willLoadLayerOnCompletion(dest_id):
            # styled once loaded, and the style saved into a GeoPackage output by the post-processor
            # (writing it here too would make QGIS ask whether to overwrite it)
            context.layerToLoadOnCompletionDetails(dest_id).setPostProcessor(
                StylePostProcessor.create("control_auto", present))
        else:
            self._store_styles([(dest_id, "control_auto", style_qml("control_auto", present))], feedback)
        return dest_id

