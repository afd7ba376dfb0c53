"""The studio's request guard (ASGI middleware): CSRF token + same Origin on every state-changing request and
every WebSocket, a Host check (DNS rebinding), and a cap on request bodies.

- A POST/PUT/PATCH/DELETE must carry ``X-Cosim-Token`` equal to the server's per-start token (served inside
  the app's page, so only a page from this server knows it) and an ``Origin`` that is this server's own.
- A WebSocket must name the token (``?token=``) and come from this server's Origin.
- The ``Host`` header must be one the server answers to (else a page of another site could reach it under a
  name that resolves to 127.0.0.1).
- A body larger than ``max_body_bytes`` is refused with 413 (by Content-Length, and counted as it arrives).
"""

from __future__ import annotations

import hmac
import json
from dataclasses import dataclass, field
from urllib.parse import parse_qs

SAFE_METHODS = {"GET", "HEAD", "OPTIONS"}
TOKEN_HEADER = "x-cosim-token"


class BodyTooLarge(Exception):
    pass


@dataclass
class GuardConfig:
    token: str
    #: the origins (scheme://host:port) of this server
    origins: set[str]
    #: the Host header values this server answers to
    hosts: set[str]
    max_body_bytes: int = 25 * 1024 * 1024
    refused: dict[str, int] = field(default_factory=dict)


def server_names(host: str, port: int) -> tuple[set[str], set[str]]:
    """(origins, hosts) of a server bound to host:port (loopback also by its names)."""
    names = {host}
    if host in ("127.0.0.1", "localhost", "::1"):
        names |= {"127.0.0.1", "localhost"}
    if host in ("0.0.0.0", "::", "[::]"):  # every address: the names other machines reach this one by
        import socket
        hostname = socket.gethostname()
        names |= {"127.0.0.1", "localhost", hostname, socket.getfqdn()}
        try:
            names |= {info[4][0] for info in socket.getaddrinfo(hostname, None)}
        except OSError:
            pass
    hosts = {f"{n}:{port}" for n in names} | {f"[{n}]:{port}" for n in names if ":" in n}
    origins = {f"http://{h}" for h in hosts}
    return origins, hosts


async def _reply(send, status: int, message: str) -> None:
    body = json.dumps({"error": message}).encode()
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]})
    await send({"type": "http.response.body", "body": body})


class RequestGuard:
    """Wraps the app: refuses what :class:`GuardConfig` does not allow (see the module)."""

    def __init__(self, app, config: GuardConfig) -> None:
        self.app = app
        self.cfg = config

    def _count(self, why: str) -> None:
        self.cfg.refused[why] = self.cfg.refused.get(why, 0) + 1

    async def __call__(self, scope, receive, send):
        if scope["type"] not in ("http", "websocket"):
            return await self.app(scope, receive, send)
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope.get("headers", [])}
        if headers.get("host") not in self.cfg.hosts:
            self._count("host")
            if scope["type"] == "websocket":
                return await send({"type": "websocket.close", "code": 4403})
            return await _reply(send, 421, f"unknown Host {headers.get('host')!r}: open the studio at the address "
                                           "it printed")
        if scope["type"] == "websocket":
            token = (parse_qs(scope.get("query_string", b"").decode()).get("token") or [""])[0]
            if headers.get("origin") not in self.cfg.origins or not hmac.compare_digest(token, self.cfg.token):
                self._count("websocket")
                return await send({"type": "websocket.close", "code": 4403})
            return await self.app(scope, receive, send)
        if scope["method"] not in SAFE_METHODS:
            if headers.get("origin") not in self.cfg.origins:
                self._count("origin")
                return await _reply(send, 403, "cross-origin request refused (the Origin is not this studio's)")
            if not hmac.compare_digest(headers.get(TOKEN_HEADER, ""), self.cfg.token):
                self._count("token")
                return await _reply(send, 403, "missing or wrong X-Cosim-Token (reload the studio's page)")
        length = headers.get("content-length")
        if length is not None and length.isdigit() and int(length) > self.cfg.max_body_bytes:
            self._count("size")
            return await _reply(send, 413, f"request body of {int(length)} bytes is over the studio's limit of "
                                           f"{self.cfg.max_body_bytes} bytes")
        seen = 0
        limit = self.cfg.max_body_bytes

        async def counted_receive():
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > limit:
                    raise BodyTooLarge()
            return message

        try:
            return await self.app(scope, counted_receive, send)
        except BodyTooLarge:
            self._count("size")
            return await _reply(send, 413, f"request body over the studio's limit of {limit} bytes")
