"""Helpers for the explorer tests: an in-process server on a free port, and a Starlette
TestClient that talks to the app as the page does (allowed Host, the launch token)."""

from __future__ import annotations

import contextlib
import threading
import time
import warnings

from dfiglab.params import PAPER_CASE, Case

with warnings.catch_warnings():
    # Starlette 1.x prefers httpx2 but supports httpx, the maintained client we pin
    warnings.simplefilter("ignore")
    from starlette.testclient import TestClient

class StubJobs:
    """Stand-in job manager (no worker process). ``accept``: submissions get a queued job
    (the HTTP property tests); otherwise a submission fails the test (tests that never
    simulate)."""

    def __init__(self, accept: bool = False):
        self.accept = accept
        self.n = 0

    def submit(self, case_dict, options, client=""):
        if not self.accept:
            raise AssertionError("no simulation expected here")
        from dfiglab.explore.jobs import JobState
        self.n += 1
        return JobState(f"job{self.n}", self.n)

    def get(self, job_id):
        return None

    def cancel(self, job_id):
        return None

    def close(self):
        pass


BASE_URL = "http://127.0.0.1:8765"
"""Where the test client pretends the app is served (an allowed Host)."""


def authorized_client(app, **kwargs) -> TestClient:
    """A TestClient on :data:`BASE_URL` sending the app's launch token in the
    ``Authorization: token ...`` header (as a script would; the page uses the cookie)."""
    return TestClient(app, base_url=BASE_URL,
                      headers={"Authorization": f"token {app.state.token}"}, **kwargs)


@contextlib.contextmanager
def running_server(case: Case = PAPER_CASE, app=None, **app_kwargs):
    """Serve the explorer app (``app``, default ``create_app(case, **app_kwargs)``) on
    127.0.0.1:<free port> in a thread; yields the URL with the launch token
    (``http://127.0.0.1:<port>/?token=...``)."""
    import uvicorn

    from dfiglab.explore.app import create_app
    from dfiglab.explore.server import bind_socket, url_of

    sock = bind_socket("127.0.0.1", 0)
    app = create_app(case, **app_kwargs) if app is None else app
    server = uvicorn.Server(uvicorn.Config(app, log_level="warning", lifespan="on"))
    server.install_signal_handlers = lambda: None        # not the main thread
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    t0 = time.monotonic()
    while not server.started:
        if time.monotonic() - t0 > 20 or not thread.is_alive():
            raise RuntimeError("explorer test server did not start")
        time.sleep(0.02)
    try:
        yield url_of(sock, app.state.token)
    finally:
        server.should_exit = True
        thread.join(10)
        sock.close()
