"""Messages from a page are untrusted: whatever json.loads rejects gets an error reply."""

from __future__ import annotations

import aiohttp

from companion.watch.hub import Watch, WatchOptions
from companion.watch.server import MAX_MESSAGE, Client, WatchServer


def _server() -> tuple[WatchServer, Client]:
    server = WatchServer(Watch(WatchOptions(gcs=None, http_port=0)))
    return server, Client(ws=None, authorized=False)  # type: ignore[arg-type]  # never sent to


def test_malformed_json_is_named_with_its_position() -> None:
    server, client = _server()
    reply = server._handle(client, '{"type": ')
    assert reply["type"] == "error"
    assert "not JSON" in reply["error"] and "at character 9" in reply["error"]
    assert server.bad_messages == 1


def test_json_nested_too_deep_is_an_error_reply_not_an_exception() -> None:
    server, client = _server()
    deep = "[" * (MAX_MESSAGE - 1)  # fits under the size limit, deeper than the parser recurses
    reply = server._handle(client, deep)
    assert reply["type"] == "error" and "not JSON" in reply["error"]
    assert server._handle(client, '{"type": "ping"}') == {"type": "pong"}  # and it goes on
    assert server.bad_messages == 1


async def test_port_zero_is_read_back_from_the_bound_socket() -> None:
    server = await WatchServer(Watch(WatchOptions(gcs=None)), port=0).start()
    try:
        assert server.port != 0
        async with aiohttp.ClientSession() as s, s.get(server.url(token=False)) as r:
            assert r.status == 200 and "<html" in (await r.text()).lower()
    finally:
        await server.close()
