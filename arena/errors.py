"""Errors the ``arena`` command reports as one line and exit status 2."""


class UsageError(Exception):
    """A mistake in what the user asked for; the message says which."""
