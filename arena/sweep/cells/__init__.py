"""The kinds of cell a sweep can run, one module each, registered in :mod:`.registry`."""
