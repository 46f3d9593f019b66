"""A TCP relay on loopback that can cut the network: a Zenoh client connects to it instead of the
router, and `cut()` stops carrying bytes both ways (as a pulled cable or a dead Wi-Fi does: the
TCP connection stays, the bytes wait in the sockets' buffers), `restore()` carries them again,
so what queued up arrives in a burst, seconds late. Used by the gateway's fault tests and
bench/safety.py.
"""
from __future__ import annotations

import selectors
import socket
import threading
import time


class NetCut:
    def __init__(self, target_port: int, host: str = "127.0.0.1") -> None:
        self.target = (host, target_port)
        self._listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._listener.bind((host, 0))
        self._listener.listen(16)
        self.port = self._listener.getsockname()[1]
        self.endpoint = f"tcp/{host}:{self.port}"
        self._carrying = threading.Event()
        self._carrying.set()
        self._stop = threading.Event()
        self._sel = selectors.DefaultSelector()
        self._lock = threading.Lock()
        self._pairs: list[tuple[socket.socket, socket.socket]] = []
        self.cut_at: float | None = None
        self.restored_at: float | None = None
        self._thread = threading.Thread(target=self._run, name="netcut", daemon=True)
        self._thread.start()

    # -- control
    def cut(self) -> float:
        self._carrying.clear()
        self.cut_at = time.monotonic()
        return self.cut_at

    def restore(self) -> float:
        self.restored_at = time.monotonic()
        self._carrying.set()
        return self.restored_at

    def close(self) -> None:
        self._stop.set()
        self._carrying.set()
        self._thread.join(timeout=2.0)
        with self._lock:
            for a, b in self._pairs:
                for s in (a, b):
                    try:
                        s.close()
                    except OSError:
                        pass
        self._listener.close()

    def __enter__(self) -> "NetCut":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- the pump
    def _run(self) -> None:
        self._listener.setblocking(False)
        self._sel.register(self._listener, selectors.EVENT_READ, None)
        while not self._stop.is_set():
            if not self._carrying.is_set():
                self._carrying.wait(0.05)
                continue
            for key, _ in self._sel.select(timeout=0.02):
                if key.data is None:
                    self._accept()
                else:
                    self._forward(key.fileobj, key.data)

    def _accept(self) -> None:
        try:
            client, _ = self._listener.accept()
        except OSError:
            return
        server = socket.create_connection(self.target)
        for s in (client, server):
            s.setblocking(False)
            s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        with self._lock:
            self._pairs.append((client, server))
        self._sel.register(client, selectors.EVENT_READ, server)
        self._sel.register(server, selectors.EVENT_READ, client)

    def _forward(self, src: socket.socket, dst: socket.socket) -> None:
        try:
            data = src.recv(65536)
        except BlockingIOError:
            return
        except OSError:
            data = b""
        if not data:
            self._drop(src, dst)
            return
        try:
            dst.setblocking(True)
            dst.sendall(data)
            dst.setblocking(False)
        except OSError:
            self._drop(src, dst)

    def _drop(self, a: socket.socket, b: socket.socket) -> None:
        for s in (a, b):
            try:
                self._sel.unregister(s)
            except (KeyError, ValueError):
                pass
            try:
                s.close()
            except OSError:
                pass
