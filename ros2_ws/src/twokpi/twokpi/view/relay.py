"""The live view's front door: both names of the Foxglove WebSocket protocol on one port.

foxglove-sdk 0.30's server accepts only the subprotocol `foxglove.sdk.v1`; a client that
offers `foxglove.websocket.v1`, the name of the published ws-protocol specification and
of `@foxglove/ws-protocol`, `foxglove_bridge` 0.8, Lichtblick before December 2025 and
roslibjs-foxglove, gets HTTP 400. The messages are the same under both names. The relay
listens on the view's address, accepts either name (answering with the one the client
offered), and passes every frame unchanged to and from the SDK's server, which listens
on a loopback port of its own: one upstream connection per client, so each client is
still a sink of its own in the SDK (its latched messages, its queue). A client that
offers neither name is refused with HTTP 400 naming both, as the SDK would.

Backpressure stays per client: a client that reads slowly stalls only its own pump,
and the SDK then drops that client's oldest data, as it does for a direct client.
"""

from __future__ import annotations

import asyncio
import threading
from http import HTTPStatus

from websockets.asyncio.client import connect
from websockets.asyncio.server import ServerConnection, serve
from websockets.exceptions import ConnectionClosed

#: The names a client may offer, the SDK's own first.
SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")
UPSTREAM_SUBPROTOCOL = SUBPROTOCOLS[0]


def offered(header: str | None) -> list[str]:
    """The subprotocols of a Sec-WebSocket-Protocol header, in the client's order."""
    return [p.strip() for p in (header or "").split(",") if p.strip()]


class Relay:
    """Serves ws://host:port in a thread of its own, relaying to `upstream_url`."""

    def __init__(self, host: str, port: int, upstream_url: str):
        self._upstream = upstream_url
        self._loop = asyncio.new_event_loop()
        self._started = threading.Event()
        self._error: OSError | None = None
        self._server = None
        self.port = port
        self._thread = threading.Thread(target=self._run, args=(host, port),
                                        name="view-relay", daemon=True)
        self._thread.start()
        self._started.wait()
        if self._error is not None:
            raise self._error

    def _run(self, host: str, port: int) -> None:
        async def start():  # websockets binds the server to the loop that runs this
            return await serve(self._client, host, port, subprotocols=list(SUBPROTOCOLS),
                               process_request=self._refuse_unknown, compression=None,
                               max_size=None)

        asyncio.set_event_loop(self._loop)
        try:
            self._server = self._loop.run_until_complete(start())
            self.port = self._server.sockets[0].getsockname()[1]
        except OSError as err:  # a busy port, an address not of this machine
            self._error = err
            return
        finally:
            self._started.set()
        self._loop.run_forever()

    @staticmethod
    def _refuse_unknown(connection: ServerConnection, request):
        if not set(offered(request.headers.get("Sec-WebSocket-Protocol"))) & set(SUBPROTOCOLS):
            return connection.respond(
                HTTPStatus.BAD_REQUEST,
                f"offer the subprotocol {SUBPROTOCOLS[0]} or {SUBPROTOCOLS[1]}\n")
        return None

    async def _client(self, client: ServerConnection) -> None:
        try:
            async with connect(self._upstream, subprotocols=[UPSTREAM_SUBPROTOCOL],
                               compression=None, max_size=None, proxy=None) as upstream:
                pumps = [asyncio.ensure_future(_pump(client, upstream)),
                         asyncio.ensure_future(_pump(upstream, client))]
                _, pending = await asyncio.wait(pumps, return_when=asyncio.FIRST_COMPLETED)
                for pump in pending:
                    pump.cancel()
        except (OSError, ConnectionClosed):
            pass  # the SDK's server is stopping: the client's connection closes with it

    def stop(self) -> None:
        async def close():
            self._server.close()
            await self._server.wait_closed()

        if self._server is not None:
            asyncio.run_coroutine_threadsafe(close(), self._loop).result(timeout=10)
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(timeout=10)


async def _pump(source, sink) -> None:
    """Every frame of `source` to `sink`, as it came (text or binary), until either closes."""
    try:
        async for frame in source:
            await sink.send(frame)
    except ConnectionClosed:
        pass
