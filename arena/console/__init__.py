"""The operator console: the reference system's planning and motion GUIs as one web page.

``session.py`` runs the mission loop in its own thread; ``dispatch.py`` and
``lanes.py`` bring the browsers' commands to it, ``listeners.py`` and
``state_feed.py`` turn its events and state into messages; ``messages.py``
validates what a browser sends; ``app.py`` is the ASGI application (Starlette)
that serves the page and a WebSocket per browser; ``static/`` holds the page
(native ES modules, no build step).
"""
