"""The comparator dock (issue 19 item 4): the scans of a project in linked pixel-space views,
the automatic steps as tasks, control measurement; every computation is a core call."""
