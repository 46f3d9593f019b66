"""Serving a page of the system (the dashboard, the calibration page) from an asyncio loop.

aiohttp's runner without its signal handling (the bus node owns SIGINT/SIGTERM) and without an
access log; a port that cannot be bound ends the service with one clear line, not a traceback.
"""
from __future__ import annotations

import asyncio
import json
import logging
from typing import Callable, Coroutine, Iterable

from aiohttp import web


def error(status: int, text: str) -> web.Response:
    """A page API's error: the status and {"error": text}."""
    return web.json_response({"error": text}, status=status)


async def json_object(request: web.Request, shape: str = "") -> dict:
    """The request's body as a JSON object (an empty body is {}); ValueError, with what was wrong
    and the `shape` expected, for anything else."""
    try:
        body = json.loads(await request.text() or "{}")
    except ValueError as exc:  # not JSON, or not UTF-8
        raise ValueError(f"the body is not JSON: {exc}") from None
    if not isinstance(body, dict):
        raise ValueError("the body must be a JSON object" + (f": {shape}" if shape else ""))
    return body


async def serve_app(app: web.Application, host: str, port: int, running: Callable[[], bool], *, name: str,
                    log: logging.Logger, title: str = "", what: str = "", tasks: Iterable[Coroutine] = ()) -> None:
    """Serve `app` on host:port until `running()` turns false, with `tasks` (coroutines) beside it.
    A task that fails ends the service with its exception; one that returns is let be. The URL is
    logged as "<title> on http://host:port/ (<what>)"; `name` begins the line of a failure."""
    runner = web.AppRunner(app, handle_signals=False, access_log=None)
    await runner.setup()
    try:
        await web.TCPSite(runner, host, port).start()
    except OSError as exc:
        await runner.cleanup()
        raise SystemExit(f"{name}: cannot serve on {host}:{port}: {exc}") from None
    bound = runner.addresses[0][1] if runner.addresses else port
    log.info("%s on http://%s:%d/%s", title or name, host, bound, f" ({what})" if what else "")
    started = [asyncio.create_task(t) for t in tasks]
    try:
        while running():
            failed = next((t for t in started if t.done() and not t.cancelled() and t.exception()), None)
            if failed is not None:
                raise failed.exception()
            await asyncio.sleep(0.1)
    finally:
        for t in started:
            t.cancel()
        await runner.cleanup()
