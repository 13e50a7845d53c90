"""Helpers for the explorer tests: an in-process server on a free port."""

from __future__ import annotations

import contextlib
import threading
import time

from dfiglab.params import PAPER_CASE, Case


@contextlib.contextmanager
def running_server(case: Case = PAPER_CASE):
    """Serve the explorer app on 127.0.0.1:<free port> in a thread; yields the URL."""
    import uvicorn

    from dfiglab.explore.app import create_app
    from dfiglab.explore.server import bind_socket, url_of

    sock = bind_socket("127.0.0.1", 0)
    server = uvicorn.Server(uvicorn.Config(create_app(case), log_level="warning",
                                           lifespan="on"))
    server.install_signal_handlers = lambda: None        # not the main thread
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    t0 = time.monotonic()
    while not server.started:
        if time.monotonic() - t0 > 20 or not thread.is_alive():
            raise RuntimeError("explorer test server did not start")
        time.sleep(0.02)
    try:
        yield url_of(sock)
    finally:
        server.should_exit = True
        thread.join(10)
        sock.close()
