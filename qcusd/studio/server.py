"""The studio's web server: a Starlette app over one shot, and the loop that serves it.

Every request needs the session's token (403 without it). Files are served only from the
shot's folder (:func:`qcusd.studio.security.inside`); the plate and the masks the shot names
are served by role (``/img/plate``, ``/img/overlay/…``) as qcusd's reader resolves them, so no
request names a path outside the folder. Writes go only to the shot file, through the tools.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
from importlib import resources

from ..exceptions import QcusdError, StudioError
from . import actions, images, security
from .preview import Preview
from .state import shot_state

STATIC = resources.files("qcusd.studio") / "static"
CONTENT_TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8",
                 ".css": "text/css; charset=utf-8", ".png": "image/png", ".jpg": "image/jpeg",
                 ".jpeg": "image/jpeg", ".json": "application/json", ".usda": "text/plain; charset=utf-8",
                 ".txt": "text/plain; charset=utf-8", ".md": "text/plain; charset=utf-8"}


class TokenMiddleware:
    """Pure ASGI: any HTTP or websocket request without the right token gets 403, before
    routing (so not even a 404 tells what exists)."""

    def __init__(self, app, token: str):
        self.app, self.token = app, token

    async def __call__(self, scope, receive, send):
        if scope["type"] in ("http", "websocket"):
            from starlette.requests import HTTPConnection
            from starlette.responses import PlainTextResponse

            conn = HTTPConnection(scope)
            given = security.request_token(dict(conn.query_params), dict(conn.headers))
            if not security.token_ok(self.token, given):
                await PlainTextResponse("403: a valid token is required", status_code=403)(scope, receive, send)
                return
        await self.app(scope, receive, send)


def create_app(shot_path: str, token: str, *, preview: Preview | None = None, auto_preview: bool = True):
    """The studio's ASGI app for the shot at ``shot_path`` (its folder is the only one served).
    ``preview``: the render worker (default: qcusd.studio.preview.STEPS); ``auto_preview``: every
    edit starts a new preview (otherwise only the page's button does)."""
    from starlette.applications import Starlette
    from starlette.concurrency import run_in_threadpool
    from starlette.requests import Request
    from starlette.responses import FileResponse, JSONResponse, Response
    from starlette.routing import Route

    session = actions.Session(os.path.abspath(shot_path))
    preview = preview or Preview(session.shot_path)

    def error(exc: Exception, status: int = 400):
        return JSONResponse({"error": str(exc).splitlines()[0] if str(exc) else type(exc).__name__}, status_code=status)

    def png(data: bytes | None):
        if data is None:
            return Response(status_code=404)
        return Response(data, media_type="image/png", headers={"Cache-Control": "no-store"})

    async def index(request: Request):
        # the page's own links carry the token (it is URL-safe base64: nothing to escape)
        page = (STATIC / "index.html").read_bytes().replace(b"__TOKEN__", token.encode())
        return Response(page, media_type=CONTENT_TYPES[".html"],
                        headers={"Cache-Control": "no-store"})

    async def static(request: Request):
        name = request.path_params["name"]
        names = {p.name for p in STATIC.iterdir()}
        if name not in names:  # a fixed listing: no path is built from the request
            return Response(status_code=404)
        suffix = os.path.splitext(name)[1]
        return Response((STATIC / name).read_bytes(), media_type=CONTENT_TYPES.get(suffix, "application/octet-stream"))

    async def files(request: Request):
        try:
            real = security.inside(session.folder, request.path_params["path"], what="file")
        except StudioError as exc:
            return error(exc, 403)
        if not os.path.isfile(real):
            return Response(status_code=404)
        return FileResponse(real, media_type=CONTENT_TYPES.get(os.path.splitext(real)[1].lower(),
                                                                "application/octet-stream"))

    def _state():
        return shot_state(session)

    async def state(request: Request):
        try:
            return JSONResponse(await run_in_threadpool(_state))
        except QcusdError as exc:
            return error(exc)

    def _plate():
        from ..shot import read_shot

        shot = read_shot(session.shot_path)
        if shot.plate is None:
            raise StudioError(f"{session.shot_path}: no readable QcPlate (expected one with qc:file)")
        return images.png_bytes(images.rgb8(shot.plate.pixels(shot.frames.start)))

    async def plate(request: Request):
        try:
            return png(await run_in_threadpool(_plate))
        except QcusdError as exc:
            return error(exc)

    def _overlay(kind: str, prim: str):
        from ..shot import read_shot

        shot = read_shot(session.shot_path)
        if kind == "proxy":
            mask = next((p.mask for p in shot.proxies if p.path == prim), None)
            tint = "proxy"
        elif kind == "shadow":
            mask = next((lt.shadow_mask for lt in shot.lights if lt.path == prim), None)
            mask = None if mask is None else 1.0 - mask  # tinted where the plate is in shadow
            tint = "shadow"
        elif kind == "ratio":
            from ..imageio import read_channel
            from .state import ratio_file

            if not any(lt.path == prim for lt in shot.lights):
                raise StudioError(f"overlay ratio: {prim!r} is not a light of the shot")
            path = security.inside(session.folder, ratio_file(prim), what="ratio image")
            return images.png_bytes(images.ratio_image(read_channel(path, ("Y", "R")))) if os.path.isfile(path) else None
        elif kind == "region":
            mask = next((m.region for m in shot.shadow_models if m.path == prim), None)
            tint = "region"
        else:
            raise StudioError(f"overlay {kind!r}: expected proxy, shadow, ratio or region")
        return None if mask is None else images.png_bytes(images.tint(mask, tint))

    async def overlay(request: Request):
        try:
            return png(await run_in_threadpool(_overlay, request.path_params["kind"],
                                               request.query_params.get("prim", "")))
        except QcusdError as exc:
            return error(exc)

    async def tool(request: Request):
        try:
            params = await request.json()
        except (ValueError, UnicodeDecodeError):
            return error(StudioError("expected a JSON object of parameters"))
        name = request.path_params["tool"]
        try:
            done = await run_in_threadpool(actions.apply, session, name, params)
        except QcusdError as exc:
            return error(exc)
        if auto_preview and name != "light_fit" and session.history:
            preview.schedule()  # an edit: the running render is stale
        return JSONResponse(json.loads(json.dumps(done, default=_jsonable)))

    async def undo(request: Request):
        try:
            done = await run_in_threadpool(session.undo)
        except QcusdError as exc:
            return error(exc)
        if auto_preview:
            preview.schedule()
        return JSONResponse(done)

    async def preview_start(request: Request):
        return JSONResponse({"generation": preview.start()})

    async def preview_status(request: Request):
        return JSONResponse(json.loads(json.dumps(preview.status(), default=_jsonable)))

    async def preview_image(request: Request):
        return png(preview.image(request.path_params["aov"]))

    routes = [
        Route("/", index),
        Route("/static/{name}", static),
        Route("/files/{path:path}", files),
        Route("/api/state", state),
        Route("/api/tool/{tool}", tool, methods=["POST"]),
        Route("/api/undo", undo, methods=["POST"]),
        Route("/api/preview", preview_status),
        Route("/api/preview/start", preview_start, methods=["POST"]),
        Route("/img/plate", plate),
        Route("/img/overlay/{kind}", overlay),
        Route("/img/preview/{aov}", preview_image),
    ]
    @contextlib.asynccontextmanager
    async def lifespan(app):
        yield
        preview.stop()  # no worker outlives the server

    app = Starlette(routes=routes, lifespan=lifespan)
    app.state.session = session
    app.state.preview = preview
    return TokenMiddleware(app, token)


def _jsonable(v):
    import numpy as np

    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    return str(v)


def new_shot(plate_path: str) -> str:
    """``--new PLATE``: write ``shot.usda`` beside the photo with a minimal QcPlate (no camera:
    the book's parallel projection until the camera tool writes one). Refuses to overwrite."""
    from pxr import Sdf, Usd, UsdGeom

    from .. import schema as qc
    from ..imageio import atomic_path, image_info

    plate = os.path.abspath(plate_path)
    if not os.path.isfile(plate):
        raise StudioError(f"--new {plate_path}: no such file (expected a photograph)")
    image_info(plate)  # a readable image, or the one-line error
    shot = os.path.join(os.path.dirname(plate), "shot.usda")
    if os.path.exists(shot):
        raise StudioError(f"--new {plate_path}: {shot} exists (expected none; open it with 'qcusd studio {shot}')")
    layer = Sdf.Layer.CreateAnonymous(".usda")
    stage = Usd.Stage.Open(layer)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    world = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(world.GetPrim())
    qc.Plate.Define(stage, "/World/Plate").CreateFileAttr().Set(Sdf.AssetPath("./" + os.path.basename(plate)))
    layer.documentation = f"A new shot of {os.path.basename(plate)} (qcusd studio --new)."
    with atomic_path(shot) as tmp:
        if not layer.Export(tmp):
            raise StudioError(f"{shot}: cannot write")
    return shot


def serve(shot_path: str, *, host: str = "127.0.0.1", port: int = 8765, out=None) -> int:
    """Bind, print the URL with its token, and serve until interrupted."""
    import sys

    import uvicorn

    from ..shot import read_shot

    out = out or sys.stdout
    if not os.path.isfile(shot_path):
        raise StudioError(f"{shot_path}: no such shot file")
    read_shot(shot_path)  # unreadable layers are the one-line error, before anything binds
    token = security.new_token()
    try:
        sock = socket.create_server((host, port))
    except OSError as exc:
        raise StudioError(f"--host {host} --port {port}: cannot listen ({exc.strerror or exc})") from None
    bound = sock.getsockname()[1]
    shown = host if ":" not in host else f"[{host}]"
    print(f"http://{shown}:{bound}/?token={token}", file=out, flush=True)
    app = create_app(shot_path, token)
    config = uvicorn.Config(app, log_level="warning", lifespan="on")
    server = uvicorn.Server(config)
    try:
        server.run(sockets=[sock])
    finally:
        sock.close()
    return 0
