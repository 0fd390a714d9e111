"""A chat-completions server on 127.0.0.1 for the LLM tests: real HTTP, scripted replies.

It speaks the part of the OpenAI protocol the agent uses (``POST /v1/chat/completions`` answered with
``choices[0].message.content`` and ``usage``), so the tests exercise the real ``openai`` client end to
end. Each request takes the next :class:`Scripted` response of the script; when the script is used up,
``default`` answers. Every request body is kept in :attr:`FakeChatServer.requests`.
"""
from __future__ import annotations

import dataclasses
import json
import threading
import time
from collections.abc import Callable
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any


@dataclasses.dataclass(frozen=True)
class Scripted:
    """One response: a reply text (status 200), an HTTP error or a raw body, optionally after a delay."""

    content: str = ""
    status: int = 200
    delay_s: float = 0.0
    headers: tuple[tuple[str, str], ...] = ()
    raw_body: bytes | None = None  # sent as is (status 200) instead of a chat completion


def reply(content: str) -> Scripted:
    return Scripted(content=content)


def http_error(status: int, **headers: str) -> Scripted:
    return Scripted(status=status, headers=tuple((k.replace("_", "-"), v) for k, v in headers.items()))


def slow(delay_s: float, content: str) -> Scripted:
    return Scripted(content=content, delay_s=delay_s)


def raw(body: bytes) -> Scripted:
    return Scripted(raw_body=body)


class FakeChatServer:
    """A ``ThreadingHTTPServer`` on an ephemeral loopback port, serving a script of responses.

    :param script: the responses of the first requests, in order.
    :param default: answers a request (its JSON body) once the script is used up.
    """

    def __init__(self, script: list[Scripted] | None = None,
                 default: Callable[[dict[str, Any]], Scripted] | None = None):
        self.script = list(script or [])
        self.default = default or (lambda body: http_error(500))
        self.requests: list[dict[str, Any]] = []
        self._lock = threading.Lock()
        self._server = ThreadingHTTPServer(("127.0.0.1", 0), self._handler_class())
        self._server.daemon_threads = True  # a handler still sleeping on a "slow" reply must not block shutdown
        self._thread = threading.Thread(target=self._server.serve_forever, name="fake-chat-server", daemon=True)

    @property
    def url(self) -> str:
        """The base URL to give the client (``.../v1``)."""
        return f"http://127.0.0.1:{self._server.server_address[1]}/v1"

    def __enter__(self) -> FakeChatServer:
        self._thread.start()
        return self

    def __exit__(self, *exc_info) -> None:
        self._server.shutdown()
        self._server.server_close()
        self._thread.join(timeout=5)

    def _next_response(self, body: dict[str, Any]) -> Scripted:
        with self._lock:
            self.requests.append(body)
            return self.script.pop(0) if self.script else self.default(body)

    def _handler_class(self) -> type[BaseHTTPRequestHandler]:
        server = self

        class Handler(BaseHTTPRequestHandler):
            def do_POST(self) -> None:
                if self.path != "/v1/chat/completions":
                    self._send(404, {"error": {"message": f"no route {self.path}", "type": "not_found"}})
                    return
                body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
                response = server._next_response(body)
                time.sleep(response.delay_s)
                if response.raw_body is not None:
                    self._send(200, response.raw_body)
                    return
                if response.status != 200:
                    self._send(response.status, {"error": {"message": f"scripted HTTP {response.status}",
                                                           "type": "server_error"}}, response.headers)
                    return
                prompt_tokens = sum(len(m["content"].split()) for m in body["messages"])
                completion_tokens = len(response.content.split())
                self._send(200, {
                    "id": f"chatcmpl-{len(server.requests)}", "object": "chat.completion", "created": int(time.time()),
                    "model": body["model"],
                    "choices": [{"index": 0, "message": {"role": "assistant", "content": response.content},
                                 "finish_reason": "stop"}],
                    "usage": {"prompt_tokens": prompt_tokens, "completion_tokens": completion_tokens,
                              "total_tokens": prompt_tokens + completion_tokens}})

            def _send(self, status: int, payload: dict | bytes, headers: tuple[tuple[str, str], ...] = ()) -> None:
                data = payload if isinstance(payload, bytes) else json.dumps(payload).encode()
                try:
                    self.send_response(status)
                    self.send_header("Content-Type", "application/json")
                    self.send_header("Content-Length", str(len(data)))
                    for name, value in headers:
                        self.send_header(name, value)
                    self.end_headers()
                    self.wfile.write(data)
                except (BrokenPipeError, ConnectionResetError):
                    pass  # the client gave up waiting (the "slow" case): nothing to answer

            def log_message(self, format: str, *args: Any) -> None:
                pass  # keep pytest's output clean

        return Handler
