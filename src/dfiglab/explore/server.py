"""Serve the explorer with uvicorn: bound to 127.0.0.1 unless told otherwise, the URL
printed once the socket is bound, a clean stop on Ctrl-C (SIGINT -> exit status 0)."""

from __future__ import annotations

import socket
import sys
from collections.abc import Callable

from dfiglab.params import Case

__all__ = ["bind_socket", "serve", "LOCAL_HOSTS"]

LOCAL_HOSTS = ("127.0.0.1", "localhost", "::1")


def bind_socket(host: str, port: int) -> socket.socket:
    """A listening TCP socket on ``host:port`` (port 0 picks a free one); raises OSError."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
        sock.listen(64)
    except OSError:
        sock.close()
        raise
    sock.set_inheritable(True)
    return sock


def url_of(sock: socket.socket) -> str:
    host, port = sock.getsockname()[:2]
    return f"http://[{host}]:{port}/" if ":" in host else f"http://{host}:{port}/"


def serve(case: Case, sock: socket.socket, on_ready: Callable[[str], None] | None = None,
          log_level: str = "warning") -> int:
    """Run the app on ``sock`` until Ctrl-C / SIGTERM; returns 0 after a clean stop."""
    import uvicorn

    from dfiglab.explore.app import create_app

    config = uvicorn.Config(create_app(case), log_level=log_level, access_log=False,
                            lifespan="on", timeout_graceful_shutdown=3)
    server = uvicorn.Server(config)
    url = url_of(sock)
    try:
        if on_ready is not None:
            on_ready(url)
        server.run(sockets=[sock])
    except KeyboardInterrupt:          # uvicorn re-raises the SIGINT it handled (or it came
        pass                           # before uvicorn took over the signals)
    finally:
        sock.close()
    print("dfiglab explore: stopped", file=sys.stderr)
    return 0
