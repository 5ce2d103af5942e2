"""The simulator of flights with their truth, and flight planning by simulation."""
