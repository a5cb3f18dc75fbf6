"""Route planning over the occupancy map: RRT* and Informed RRT*, route post-processing,
an exact shortest-route reference, many robots in parallel, route crossings."""
