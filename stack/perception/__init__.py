"""Perception: overhead frames -> table calibration, robot poses, obstacle polygons,
and the occupancy map with its guard band and distance field."""
