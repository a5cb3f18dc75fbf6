"""Sweeps: many seeded cells (a planning run, or a mission on the twin) over a grid of
parameters, run in a local process pool or as Ray tasks, gathered in one table.

``spec`` reads and checks a sweep spec and expands its grid into cells;
``cells/`` holds the kinds of cell (a registry); ``worker`` runs one cell in
whatever process it lands in; ``executors`` send cells to a local pool or to
Ray; ``table`` keeps the rows (Parquet and CSV); ``runner`` ties them together
for ``arena sweep``; ``report`` writes ``arena report``'s Markdown and plots.
"""
