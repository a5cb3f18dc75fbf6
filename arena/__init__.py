"""The application layer: the ``arena`` command and adapters (recordings) that
compose the stack with a backend. The stack never imports this package."""
