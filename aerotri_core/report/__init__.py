"""report.html: sections and tables, and the plots."""
