"""QGIS adapters: the core's results as QGIS layers, styles and GeoPackages, and QGIS layers
read as the core's tables (control points). No photogrammetry here."""
