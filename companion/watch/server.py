"""The web side: one page, its static assets, and a WebSocket per open page (aiohttp).

Every asset is served from ``static/`` (no CDN, no map tiles). The WebSocket URL carries the
token the process printed at start; a page without it sees everything and may not act.
Whatever a client sends is untrusted: non-JSON, binary, oversized or unknown messages get an
``error`` reply naming the problem and the connection (and the server) go on. A WebSocket
from another origin is refused, so a web page elsewhere cannot drive a logged-in browser's
socket (cross-site WebSocket hijacking).
"""

from __future__ import annotations

import asyncio
import contextlib
import hmac
import json
import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

from aiohttp import WSMsgType, web

from companion.watch.actions import ActionError
from companion.watch.hub import Watch

log = logging.getLogger(__name__)

STATIC = Path(__file__).with_name("static")
MAX_MESSAGE = 4096
ASSETS = {"watch.js": "text/javascript", "watch.css": "text/css"}


@dataclass(eq=False)
class Client:
    ws: web.WebSocketResponse
    authorized: bool
    sending: asyncio.Task[None] | None = None
    dropped: int = 0


@dataclass
class WatchServer:
    watch: Watch
    host: str = "127.0.0.1"
    port: int = 8080
    clients: set[Client] = field(default_factory=set)
    runner: web.AppRunner | None = None
    bad_messages: int = 0

    async def start(self) -> WatchServer:
        app = web.Application()
        app.router.add_get("/", self._index)
        app.router.add_get("/static/{name}", self._asset)
        app.router.add_get("/ws", self._ws)
        self.runner = web.AppRunner(app, access_log=None)
        await self.runner.setup()
        site = web.TCPSite(self.runner, self.host, self.port)
        await site.start()
        bound = self.runner.addresses  # port 0 asks the OS for one: read back the real one
        if bound:
            self.port = int(bound[0][1])
        self.watch.on_frame = self._broadcast
        return self

    def url(self, token: bool = True) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        q = f"/?token={self.watch.o.token}" if token else "/"
        return f"http://{host}:{self.port}{q}"

    async def close(self) -> None:
        for c in list(self.clients):
            with contextlib.suppress(Exception):
                await c.ws.close()
        if self.runner is not None:
            await self.runner.cleanup()

    # --- HTTP ----------------------------------------------------------------------------
    async def _index(self, request: web.Request) -> web.StreamResponse:
        return web.FileResponse(STATIC / "index.html", headers=_NO_STORE)

    async def _asset(self, request: web.Request) -> web.StreamResponse:
        name = request.match_info["name"]
        if name not in ASSETS:  # a fixed list: no path ever reaches the file system
            raise web.HTTPNotFound(text=f"no asset {name!r}")
        return web.FileResponse(STATIC / name, headers={"Content-Type": ASSETS[name], **_NO_STORE})

    def _same_origin(self, request: web.Request) -> bool:
        origin = request.headers.get("Origin")
        if origin is None:  # not a browser (curl, a test client): the token still guards actions
            return True
        return urlsplit(origin).netloc == request.host

    async def _ws(self, request: web.Request) -> web.StreamResponse:
        if not self._same_origin(request):
            raise web.HTTPForbidden(text="WebSocket from another origin refused")
        ws = web.WebSocketResponse(heartbeat=10.0, max_msg_size=MAX_MESSAGE)
        await ws.prepare(request)
        token = request.query.get("token", "")
        ok = hmac.compare_digest(token.encode(), self.watch.o.token.encode())
        client = Client(ws, ok)
        await ws.send_str(json.dumps(self.watch.hello(ok), separators=(",", ":")))
        self.clients.add(client)
        try:
            async for msg in ws:
                if msg.type == WSMsgType.TEXT:
                    reply = self._handle(client, msg.data)
                elif msg.type == WSMsgType.BINARY:
                    reply = self._error("binary messages are not understood; send JSON text")
                elif msg.type == WSMsgType.ERROR:
                    log.warning("watch: WebSocket error %s", ws.exception())
                    break
                else:
                    continue
                await ws.send_str(json.dumps(reply))
        finally:
            self.clients.discard(client)
        return ws

    # --- messages from pages -----------------------------------------------------------------
    def _error(self, text: str) -> dict[str, Any]:
        self.bad_messages += 1
        return {"type": "error", "error": text}

    def _handle(self, client: Client, text: str) -> dict[str, Any]:
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            return self._error(f"message is not JSON ({exc.msg} at character {exc.pos})")
        except (ValueError, RecursionError) as exc:  # nested too deep, a number too long
            return self._error(f"message is not JSON we can read ({exc})")
        if not isinstance(data, dict):
            return self._error(f"message must be a JSON object, not {type(data).__name__}")
        kind = data.get("type")
        try:
            if kind == "action":
                if not client.authorized:
                    w = self.watch
                    w.model.event(w.now(), 0, "action", f"{data.get('action')!r} refused: page "
                                  "opened without the watch token", "warn")  # fmt: skip
                    return {"type": "refused", "action": data.get("action"),
                            "reason": "refused: this page was opened without the token "
                                      "that companion watch printed at start"}  # fmt: skip
                return self.watch.action(data)
            if kind == "replay":
                return self.watch.replay_control(data)
            if kind == "ping":
                return {"type": "pong"}
        except (ActionError, ValueError) as exc:
            return self._error(str(exc))
        return self._error(f"unknown message type {kind!r}; action, replay or ping")

    # --- frames to pages ---------------------------------------------------------------------
    def _broadcast(self, frame: str) -> None:
        for c in list(self.clients):
            if c.ws.closed:
                self.clients.discard(c)
                continue
            if c.sending is not None and not c.sending.done():
                c.dropped += 1  # a slow page skips frames, it never slows the others
                continue
            c.sending = asyncio.get_running_loop().create_task(_send(c.ws, frame))


async def _send(ws: web.WebSocketResponse, frame: str) -> None:
    with contextlib.suppress(ConnectionError, RuntimeError):
        await ws.send_str(frame)


_NO_STORE = {"Cache-Control": "no-store"}
