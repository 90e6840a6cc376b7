"""The designer's web app (Starlette): the page, its static files, the API, the websocket.

Routes:

* ``GET /`` — the page (``static/index.html`` with its configuration: the token, the
  base scenarios and their first values).
* ``GET /static/...`` — the page's JavaScript and CSS, and uPlot (vendored in
  ``static/vendor/`` with its MIT licence): nothing is fetched from the internet.
* ``GET /api/health`` — ``{"ok": true}``.
* ``POST /api/predict`` — a request (:mod:`sitstand.designer.state`) in, the rise out
  (:func:`sitstand.designer.results.prediction_json`); ``X-Sitstand-Session`` names the
  caller's session (its worker, which keeps the warm starts, and its latest-wins slot;
  default ``api``).
* ``POST /api/export/toml`` — the request as a scenario file; ``POST /api/export/zip``
  — its results folder, as ``sitstand predict`` writes it, zipped.
* ``WS /api/ws`` — the page's channel: ``{"seq": n, "request": {...}}`` in,
  ``{"seq": n, "result": {...}}``, ``{"seq": n, "error": "..."}`` or ``{"seq": n,
  "superseded": true}`` out.

Security: every request's ``Host`` must be one the server was started for (no DNS
rebinding), an ``Origin``, when sent, must be the server's own, every ``/api`` call but
the health check carries the page's token (``X-Sitstand-Token``; the websocket's
``token`` query parameter), request bodies are at most
:data:`~sitstand.designer.state.MAX_REQUEST_BYTES`, every value is validated and bounded
as a scenario file's is, no path is taken from a request and nothing is evaluated.
Malformed requests get HTTP 400 with ``{"error": "<one line naming the field>"}``.
"""

from __future__ import annotations

import contextlib
import hmac
import json
import re
import secrets
from collections.abc import AsyncIterator, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import HTMLResponse, JSONResponse, Response
from starlette.routing import Mount, Route, WebSocketRoute
from starlette.staticfiles import StaticFiles
from starlette.types import ASGIApp, Receive, Scope, Send
from starlette.websockets import WebSocket, WebSocketDisconnect

from sitstand import __version__
from sitstand.designer.state import MAX_REQUEST_BYTES, Base, design_from_request, parse_json
from sitstand.designer.worker import SUPERSEDED, Pool, WorkerError, settle_heap
from sitstand.errors import InputError

STATIC = Path(str(resources.files("sitstand") / "designer" / "static"))
SESSION = re.compile(r"^[A-Za-z0-9_-]{1,64}$")
TOKEN_HEADER = "x-sitstand-token"
PAGE_HEADERS = {
    "Content-Security-Policy": "default-src 'self'; script-src 'self'; connect-src 'self'; "
                               "img-src 'self' data: blob:; style-src 'self' 'unsafe-inline'; "
                               "frame-ancestors 'none'; base-uri 'none'; form-action 'none'",
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "no-referrer",
}


def _error(message: str, status: int = 400) -> JSONResponse:
    return JSONResponse({"error": " ".join(str(message).split())}, status_code=status)


class Guard:
    """ASGI middleware: the Host, Origin, token and body-size rules (module docstring)."""

    def __init__(self, app: ASGIApp, hosts: Sequence[str], token: str) -> None:
        self.app = app
        self.hosts = {h.lower() for h in hosts}
        self.origins = {f"http://{h}" for h in self.hosts}
        self.token = token

    def refusal(self, scope: Scope) -> tuple[int, str] | None:
        headers = {k.decode("latin-1").lower(): v.decode("latin-1")
                   for k, v in scope.get("headers", [])}
        if headers.get("host", "").lower() not in self.hosts:
            return 400, f"Host: {headers.get('host', '')!r} is not this designer's address"
        origin = headers.get("origin")
        if origin is not None and origin.lower() not in self.origins:
            return 403, f"Origin: {origin!r} may not use this designer"
        path = scope.get("path", "")
        if path.startswith("/api/") and path != "/api/health":
            if scope["type"] == "websocket":
                query = scope.get("query_string", b"").decode("latin-1")
                given = dict(p.partition("=")[::2] for p in query.split("&")).get("token", "")
            else:
                given = headers.get(TOKEN_HEADER, "")
            if not hmac.compare_digest(given.encode(), self.token.encode()):
                return 403, "token: missing or wrong (the page's own requests carry it)"
        length = headers.get("content-length")
        if length is not None and (not length.isdigit() or int(length) > MAX_REQUEST_BYTES):
            return 413, f"request: larger than {MAX_REQUEST_BYTES} bytes"
        return None

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        refused = self.refusal(scope)
        if refused is None:
            await self.app(scope, receive, send)
        elif scope["type"] == "websocket":
            await send({"type": "websocket.close", "code": 1008, "reason": refused[1][:100]})
        else:
            await _error(refused[1], refused[0])(scope, receive, send)


class TooLarge(InputError):
    """A request body over the size limit (HTTP 413)."""


async def _body(request: Request) -> bytes:
    """The body, refused past the size limit while it streams in (a missing or false
    Content-Length does not get around it)."""
    chunks, size = [], 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > MAX_REQUEST_BYTES:
            raise TooLarge(f"request: larger than {MAX_REQUEST_BYTES} bytes")
        chunks.append(chunk)
    return b"".join(chunks)


def create_app(bases: dict[str, Base], *, token: str | None = None,
               hosts: Sequence[str] = ("127.0.0.1:8765", "localhost:8765"),
               workers: int = 1, initial: str | None = None,
               warm_up: bool = True) -> Starlette:
    """The designer's ASGI app.

    Args:
        bases: the scenarios requests may name (:func:`sitstand.designer.state.default_bases`).
        token: the page's token (default: a new random one; ``app.state.token``).
        hosts: the ``host:port`` values of the ``Host`` header the server answers.
        workers: solver worker processes.
        initial: the base the page opens with (default: ``aided-spring`` if present).
        warm_up: solve ``initial``'s first state when the server starts, so that the
            page's first answer comes from a warm worker.
    """
    token = token or secrets.token_urlsafe(24)
    first = initial or ("aided-spring" if "aided-spring" in bases else sorted(bases)[0])
    config = {"token": token, "version": __version__, "initial": first,
              "bases": {name: b.describe() for name, b in bases.items()}}
    # JSON in a <script> element: "<" escaped so that no value can close the element
    config_text = json.dumps(config).replace("<", "\\u003c")
    page = (STATIC / "index.html").read_text(encoding="utf-8").replace("__CONFIG__", config_text)

    @contextlib.asynccontextmanager
    async def lifespan(app: Starlette) -> AsyncIterator[None]:
        pool = Pool(workers)
        app.state.pool = pool
        pool.start()
        if warm_up:
            design = design_from_request(bases[first].defaults(), bases)
            warm = pool.loop.create_task(pool.run("warm-up", "solve", design))
            warm.add_done_callback(lambda t: t.exception() if not t.cancelled() else None)
        settle_heap()  # the server's modules, out of the collector's passes
        try:
            yield
        finally:
            pool.close()

    async def index(request: Request) -> Response:
        # the page runs only its own scripts, talks only to this server, is never framed
        return HTMLResponse(page, headers={"Cache-Control": "no-store", **PAGE_HEADERS})

    async def health(request: Request) -> Response:
        return JSONResponse({"ok": True})

    async def design_of(request: Request) -> Any:
        return design_from_request(parse_json(await _body(request)), bases)

    def session_of(request: Request) -> str:
        session = request.headers.get("x-sitstand-session", "api")
        if not SESSION.match(session):
            raise InputError("X-Sitstand-Session: 1-64 letters, digits, '-' or '_'")
        return session

    async def run(request: Request, kind: str) -> tuple[Any, Any]:
        """(the validated design, the worker's result for it)."""
        pool: Pool = request.app.state.pool
        design = await design_of(request)
        return design, await pool.run(session_of(request), kind, design)

    async def predict(request: Request) -> Response:
        try:
            _, result = await run(request, "solve")
        except InputError as exc:
            return _error(str(exc), 413 if isinstance(exc, TooLarge) else 400)
        except WorkerError as exc:
            return _worker_error(exc)
        if result is SUPERSEDED:
            return JSONResponse(SUPERSEDED, status_code=409)
        return Response(result, media_type="application/json")

    async def export_toml(request: Request) -> Response:
        try:
            design = await design_of(request)
        except InputError as exc:
            return _error(str(exc))
        name = design.scenario.name
        return Response(design.scenario.source_text, media_type="application/toml",
                        headers={"Content-Disposition": f'attachment; filename="{name}.toml"'})

    async def export_zip(request: Request) -> Response:
        try:
            design, result = await run(request, "zip")
        except InputError as exc:
            return _error(str(exc))
        except WorkerError as exc:
            return _worker_error(exc)
        if result is SUPERSEDED:
            return JSONResponse(SUPERSEDED, status_code=409)
        name = design.scenario.name
        return Response(result, media_type="application/zip",
                        headers={"Content-Disposition": f'attachment; filename="{name}.zip"'})

    async def channel(ws: WebSocket) -> None:
        await ws.accept()
        session = "ws-" + secrets.token_hex(8)
        pool: Pool = ws.app.state.pool

        async def answer(seq: int, design: Any) -> None:
            try:
                result = await pool.run(session, "solve", design)
            except WorkerError as exc:
                await _send(ws, {"seq": seq, "error": " ".join(str(exc).split())})
                return
            if result is SUPERSEDED:
                await _send(ws, {"seq": seq, "superseded": True})
            else:  # the worker's JSON as it is: the loop does not decode and re-encode it
                with contextlib.suppress(RuntimeError, WebSocketDisconnect):
                    await ws.send_text(f'{{"seq": {seq}, "result": {result.decode()}}}')

        tasks: set[Any] = set()
        try:
            while True:
                text = await ws.receive_text()
                seq = 0
                try:
                    message = parse_json(text.encode())
                    if not isinstance(message, dict) or set(message) != {"seq", "request"} \
                            or not isinstance(message["seq"], int):
                        raise InputError('message: must be {"seq": <integer>, "request": {...}}')
                    seq = message["seq"]
                    design = design_from_request(message["request"], bases)
                except InputError as exc:
                    await _send(ws, {"seq": seq, "error": str(exc)})
                    continue
                task = pool.loop.create_task(answer(seq, design))
                tasks.add(task)
                task.add_done_callback(tasks.discard)
        except WebSocketDisconnect:
            for task in tasks:  # the page has gone: its waiting job need not run
                task.cancel()

    routes = [
        Route("/", index),
        Mount("/static", StaticFiles(directory=STATIC), name="static"),
        Route("/api/health", health),
        Route("/api/predict", predict, methods=["POST"]),
        Route("/api/export/toml", export_toml, methods=["POST"]),
        Route("/api/export/zip", export_zip, methods=["POST"]),
        WebSocketRoute("/api/ws", channel),
    ]
    app = Starlette(routes=routes, lifespan=lifespan)
    app.state.token = token
    app.add_middleware(Guard, hosts=list(hosts), token=token)
    return app


def _worker_error(exc: WorkerError) -> JSONResponse:
    message = str(exc)
    if message.startswith("input: "):  # refused when the problem was built
        return _error(message.removeprefix("input: "))
    return _error(message, 500)


async def _send(ws: WebSocket, message: dict[str, Any]) -> None:
    with contextlib.suppress(RuntimeError, WebSocketDisconnect):
        await ws.send_text(json.dumps(message))
