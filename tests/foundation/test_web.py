"""venus.web.serve_app, as the dashboard and the calibration page run it: a real aiohttp server on
a loopback port, asked over HTTP."""
from __future__ import annotations

import asyncio
import logging
import socket
import urllib.request

import pytest
from aiohttp import web

from tests.conftest import free_port
from venus import measure
from venus.web import serve_app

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
