"""The desktop GUI: the main dialog, its widgets, the import form, running a project in a
``QgsTask`` and reporting the outcome in the message bar."""
