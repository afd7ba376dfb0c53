"""The studio's Starlette app: the page, its assets, the JSON API and the live WebSocket (see the package doc)."""

from __future__ import annotations

import asyncio
import contextlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from starlette.applications import Starlette
from starlette.concurrency import run_in_threadpool
from starlette.requests import Request
from starlette.responses import FileResponse, HTMLResponse, JSONResponse, Response
from starlette.routing import Mount, Route, WebSocketRoute
from starlette.staticfiles import StaticFiles
from starlette.websockets import WebSocket, WebSocketDisconnect

from cosim.bus.auth import SECRET_FILE_NAME
from cosim.bus.live import LIVE_USRPWD_FILE_NAME, LiveViewer
from cosim.errors import CosimError
from cosim.studio import maps, runs, scenarios
from cosim.studio.confine import DataRoots, PathRefused
from cosim.studio.guard import GuardConfig, RequestGuard

STATIC_DIR = Path(__file__).resolve().parent / "static"
#: files the studio never serves, wherever they are (a run's secrets)
NEVER_SERVED = {SECRET_FILE_NAME, LIVE_USRPWD_FILE_NAME, "zenoh_users"}
TOKEN_PLACEHOLDER = "__COSIM_STUDIO_TOKEN__"


@dataclass
class StudioState:
    roots: DataRoots
    guard: GuardConfig
    manager: runs.RunManager = field(init=False)

    def __post_init__(self) -> None:
        self.manager = runs.RunManager(self.roots)


def _error(e: Exception) -> JSONResponse:
    if isinstance(e, PathRefused):
        return JSONResponse({"error": str(e)}, status_code=403)
    if isinstance(e, CosimError):
        return JSONResponse({"error": str(e)}, status_code=400)
    if isinstance(e, (KeyError, TypeError, ValueError)):
        return JSONResponse({"error": f"bad request: {type(e).__name__}: {e}"}, status_code=400)
    raise e


def create_app(state: StudioState) -> Any:
    roots = state.roots

    def api(path: str, fn, method: str = "GET") -> Route:
        """A JSON endpoint: fn(params or body) in a worker thread; CosimErrors become 400/403 with the message."""
        async def endpoint(request: Request):
            try:
                if method == "GET":
                    args = dict(request.query_params)
                else:
                    raw = await request.body()
                    args = json.loads(raw or b"{}")
                    if not isinstance(args, dict):
                        raise ValueError("the body must be a JSON object")
                return JSONResponse(await run_in_threadpool(fn, args))
            except Exception as e:  # noqa: BLE001 - _error re-raises what is not ours
                return _error(e)
        return Route(path, endpoint, methods=[method])

    async def index(request: Request):
        page = STATIC_DIR / "index.html"
        if not page.is_file():
            return HTMLResponse("cosim studio: the front-end is not built (studio-frontend/build.sh)", 500)
        return HTMLResponse(page.read_text().replace(TOKEN_PLACEHOLDER, state.guard.token),
                            headers={"Cache-Control": "no-store", "X-Frame-Options": "DENY",
                                     "Content-Security-Policy": "default-src 'self'; img-src 'self' data: blob:; "
                                                                "style-src 'self' 'unsafe-inline'; "
                                                                "connect-src 'self' ws: wss:; frame-ancestors 'none'"})

    async def file(request: Request):
        try:
            p = roots.resolve(request.query_params.get("path", ""))
            if p.name in NEVER_SERVED:
                raise PathRefused(f"{p.name} is a run's secret: never served")
            if not p.is_file():
                raise PathRefused(f"no such file: {request.query_params.get('path')}")
            return FileResponse(p, headers={"Cache-Control": "no-cache"})
        except Exception as e:  # noqa: BLE001
            return _error(e)

    async def upload_image(request: Request):
        try:
            data = await request.body()
            return JSONResponse(await run_in_threadpool(maps.store_image, roots, request.query_params.get("name", ""),
                                                        data))
        except Exception as e:  # noqa: BLE001
            return _error(e)

    async def live(ws: WebSocket):
        await ws.accept()
        rel = ws.query_params.get("run", "")
        loop = asyncio.get_running_loop()
        queue: asyncio.Queue = asyncio.Queue()
        viewer = None
        try:
            def ready():
                st = state.manager.status(rel)
                return st["live"] or st.get("exit_code") is not None or st["finished"]
            await ws.send_json({"kind": "waiting", "run": rel})
            await run_in_threadpool(runs.wait_for, ready, runs.LIVE_WAIT_S)
            st = state.manager.status(rel)
            if not st["live"]:
                await ws.send_json({"kind": "error", "error": f"run {rel} has no live bus "
                                    f"(exit code {st.get('exit_code')})", "output": st.get("output", "")})
                return
            bus, secret = await run_in_threadpool(runs.live_target, roots, rel)
            viewer = await run_in_threadpool(
                LiveViewer, bus, secret, lambda m: loop.call_soon_threadsafe(queue.put_nowait, m))
            await run_in_threadpool(viewer.wait_matched, 5.0)
            await ws.send_json({"kind": "attached", "run": rel, "dt_s": bus.dt_s})

            async def from_browser():
                while True:
                    req = await ws.receive_json()
                    if isinstance(req, dict):
                        await run_in_threadpool(viewer.control, req.get("mode"), req.get("step"))

            reader = asyncio.create_task(from_browser())
            try:
                while True:
                    try:
                        msg = await asyncio.wait_for(queue.get(), timeout=1.0)
                    except asyncio.TimeoutError:
                        if reader.done():
                            break
                        st = state.manager.status(rel)
                        if not st["live"] and (st["finished"] or st.get("exit_code") is not None):
                            await ws.send_json({"kind": "end", "end_reason": "the run's bus closed",
                                                "output": st.get("output", "")})
                            break
                        continue
                    await ws.send_json(msg)
                    if msg.get("kind") == "end":
                        break
            finally:
                reader.cancel()
        except WebSocketDisconnect:
            pass
        except CosimError as e:
            await ws.send_json({"kind": "error", "error": str(e)})
        finally:
            if viewer is not None:
                await run_in_threadpool(viewer.close)
            try:
                await ws.close()
            except Exception:  # noqa: BLE001 - already closed by the browser
                pass

    def info(_):
        return {"root": str(roots.root), "folders": {k: str(v) for k, v in roots.folders.items()},
                "maps": maps.list_maps(roots), "scenarios": scenarios.list_scenarios(roots),
                "runs": runs.list_runs(roots), "mark_classes": [c for c, _ in maps.MARK_CLASSES],
                "polygon_classes": list(maps.POLYGON_CLASSES)}

    routes = [
        Route("/", index),
        Route("/api/file", file),
        Route("/api/image", upload_image, methods=["POST"]),
        WebSocketRoute("/ws/live", live),
    ]
    table = [
        ("/api/info", info, "GET"),
        ("/api/map", lambda a: maps.map_info(roots, a["path"]), "GET"),
        ("/api/lanes", lambda a: {"lanes": maps.lane_lines(roots, a["path"])}, "GET"),
        ("/api/marks/check", lambda a: {"covers_road": maps.mark_road_overlap(a["drawing"])}, "POST"),
        ("/api/map/save", lambda a: maps.save_drawing(roots, a["path"], a["drawing"]), "POST"),
        ("/api/schema", lambda a: {"sections": scenarios.schema()}, "GET"),
        ("/api/scenario", lambda a: {"data": scenarios.load(roots, a["path"])}, "GET"),
        ("/api/scenario/validate", lambda a: scenarios.validate(a["data"], a.get("where") or "the studio's scenario"),
         "POST"),
        ("/api/scenario/snap", lambda a: scenarios.snap(roots, a["data"], a["xy"], a.get("heading_deg")), "POST"),
        ("/api/scenario/plan", lambda a: scenarios.plan(roots, a["data"]), "POST"),
        ("/api/scenario/save", lambda a: scenarios.save(roots, a["name"], a["data"]), "POST"),
        ("/api/scenario/mapref", lambda a: {"map": scenarios.map_ref(roots, a["path"])}, "GET"),
        ("/api/runs", lambda a: {"runs": runs.list_runs(roots)}, "GET"),
        ("/api/runs/start", lambda a: state.manager.start(a["scenario"], a.get("transport", "inprocess"),
                                                          bool(a.get("real_time", False))), "POST"),
        ("/api/runs/status", lambda a: state.manager.status(a["run"]), "GET"),
        ("/api/replay", lambda a: runs.replay(roots, a["run"]), "GET"),
    ]
    for path, fn, method in table:
        routes.append(api(path, fn, method))
    if (STATIC_DIR / "assets").is_dir():
        routes.append(Mount("/assets", StaticFiles(directory=STATIC_DIR / "assets"), name="assets"))

    async def not_found(request, exc):
        return Response("not found", status_code=404)

    @contextlib.asynccontextmanager
    async def lifespan(app):
        yield
        state.manager.stop_all()  # runs started here stop with the studio (their folders keep what was done)

    app = Starlette(routes=routes, exception_handlers={404: not_found}, lifespan=lifespan)
    return RequestGuard(app, state.guard)
