"""venus.web.serve_app, as the dashboard and the calibration page run it: a real aiohttp server on
a loopback port, asked over HTTP."""
from __future__ import annotations

import asyncio
import logging
import socket
import urllib.request

import pytest
from aiohttp import web

from tests.conftest import free_port, post_json
from venus import measure
from venus.web import error, json_object, serve_app

log = logging.getLogger("test-web")


def app() -> web.Application:
    async def hello(request: web.Request) -> web.Response:
        return web.Response(text="hello")

    a = web.Application()
    a.add_routes([web.get("/", hello)])
    return a


def test_serves_until_running_turns_false_with_tasks_beside_it(caplog):
    port = free_port()
    state = {"running": True, "ended": False}

    async def ends_early():  # a task that returns is let be: the page goes on
        state["ended"] = True

    async def client():
        while not state["ended"]:
            await asyncio.sleep(0.01)
        body = await asyncio.to_thread(lambda: urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=5).read())
        state["running"] = False
        return body

    async def main():
        caplog.set_level(logging.INFO, "test-web")
        got = asyncio.create_task(client())
        await asyncio.wait_for(serve_app(app(), "127.0.0.1", port, lambda: state["running"], name="page", log=log,
                                         title="the page", what="pitch 0", tasks=[ends_early()]), 30)
        return await got

    assert asyncio.run(main()) == b"hello"
    assert f"the page on http://127.0.0.1:{port}/ (pitch 0)" in caplog.text
    assert not measure.wait_port(port, timeout_s=0)  # the runner cleaned up: nothing listens there now


def test_a_failing_task_ends_the_service_with_its_error():
    async def fails():
        raise RuntimeError("the pusher died")

    with pytest.raises(RuntimeError, match="the pusher died"):
        asyncio.run(asyncio.wait_for(serve_app(app(), "127.0.0.1", free_port(), lambda: True, name="page", log=log,
                                               tasks=[fails()]), 30))


def test_a_port_in_use_is_one_clear_line():
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        with pytest.raises(SystemExit, match=rf"^dashboard: cannot serve on 127.0.0.1:{port}: "):
            asyncio.run(serve_app(app(), "127.0.0.1", port, lambda: True, name="dashboard", log=log))


def test_a_json_object_or_a_clear_400():
    async def echo(request: web.Request) -> web.Response:
        try:
            return web.json_response(await json_object(request, '{"robot": ...}'))
        except ValueError as exc:
            return error(400, str(exc))

    a = web.Application()
    a.add_routes([web.post("/", echo)])
    port = free_port()
    state = {"running": True}

    async def client():
        await asyncio.to_thread(measure.wait_port, port, 10.0)
        url = f"http://127.0.0.1:{port}/"
        try:
            return [await asyncio.to_thread(post_json, url, body) for body in ({"robot": "yellow-green"}, b"",
                                                                               "[1, 2]", "{nope", b"\xff\xfe")]
        finally:
            state["running"] = False

    async def main():
        got = asyncio.create_task(client())
        await asyncio.wait_for(serve_app(a, "127.0.0.1", port, lambda: state["running"], name="page", log=log), 30)
        return await got

    ok, empty, listed, broken, binary = asyncio.run(main())
    assert ok == (200, {"robot": "yellow-green"}) and empty == (200, {})
    assert listed == (400, {"error": 'the body must be a JSON object: {"robot": ...}'})
    assert broken[0] == 400 and broken[1]["error"].startswith("the body is not JSON: ")
    assert binary[0] == 400 and binary[1]["error"].startswith("the body is not JSON: ")
