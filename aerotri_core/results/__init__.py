"""From the solution in the local frame to the tables, and writing them atomically."""
