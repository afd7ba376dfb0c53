"""cosim studio: the local web app (map editor, scenario editor, live run view, replay) over the CLI's own parts.

The server (Starlette + uvicorn, ASGI with WebSockets) serves the built front-end in ``static/`` (its sources
and build script are in the project's ``studio-frontend/``) and a JSON API that calls the same functions as
the commands: ``cosim import drawing``, the scenario schema and its validation, the planner, ``cosim run
--live``. Files are read and written only inside the project's data folders (:mod:`cosim.studio.confine`);
every state-changing request carries the server's token and a same-origin ``Origin`` (:mod:`cosim.studio.guard`).
"""
