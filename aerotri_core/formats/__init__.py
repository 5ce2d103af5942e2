"""Other tools' formats: importers into a project, exporters of a solution."""
