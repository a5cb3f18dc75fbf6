"""The operator console: the reference system's planning and motion GUIs as one web page.

``session.py`` runs the mission loop in its own thread and turns its events
into messages; ``messages.py`` validates what a browser sends; ``app.py`` is
the ASGI application (Starlette) that serves the page and a WebSocket per
browser; ``static/`` holds the page (plain ES modules, no build step).
"""
