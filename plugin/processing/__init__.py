"""The ``aerotri`` Processing provider and its algorithms, one module each on a shared base.

(Inside the plugin package this is ``aerotri.processing``; QGIS's own Processing framework
stays the top-level ``processing``.)"""
