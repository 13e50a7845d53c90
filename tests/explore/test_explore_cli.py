"""``dfiglab explore`` as a user runs it: a real process on a free port, the URL printed,
the page served, Ctrl-C (SIGINT) -> exit status 0 without a traceback; bad options -> 2."""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request

import pytest

from dfiglab.cli import main


def _start(*args):
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen([sys.executable, "-m", "dfiglab", "explore", "--no-browser", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def _url(proc, timeout_s=60):
    """(base URL, launch token, the printed line) from the command's first line."""
    t0 = time.monotonic()
    line = proc.stdout.readline()
    m = re.search(r"(http://\S+/)\?token=([A-Za-z0-9_-]{32})\s", line)
    assert m, (line, proc.poll(), time.monotonic() - t0)
    return m.group(1), m.group(2), line


def _get(url, token, **kw):
    req = urllib.request.Request(url, headers={"Authorization": f"token {token}"}, **kw)
    return urllib.request.urlopen(req, timeout=20)


def test_explore_serves_on_localhost_and_stops_cleanly_on_ctrl_c(tmp_path):
    case = tmp_path / "weak.toml"
    case.write_text('name = "weak"\n[grid]\nscr = 2.5\n[pll]\nkp_pu = 1.5\n')
    proc = _start("--port", "0", "--case", str(case), "--set", "pll.kp_pu=2.0")
    try:
        url, token, line = _url(proc)
        assert url.startswith("http://127.0.0.1:")
        assert "Ctrl-C" in line and "'weak'" in line
        with _get(url + "api/schema", token) as r:
            body = r.read()
        assert b'"pll.kp_pu":2.0' in body                   # --set over --case
        assert b'"grid.scr":2.5' in body                    # the case file
        with _get(url, token) as r:
            assert b"dfiglab explorer" in r.read()
    finally:
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    assert "stopped" in err


def _children(pid: int) -> set[int]:
    out = set()
    for task in os.listdir(f"/proc/{pid}/task"):
        with open(f"/proc/{pid}/task/{task}/children") as f:
            out |= {int(x) for x in f.read().split()}
    return out


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not os.path.isdir("/proc/self/task"), reason="needs Linux /proc")
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_a_signal_during_a_simulation_stops_the_worker_cleanly(sig):
    """Ctrl-C or SIGTERM while a simulation runs: the worker process stops too, the status is
    0 and no semaphore leaks (issue 19: SIGTERM killed the process, status -15, before the
    worker's queues were released: "resource_tracker: There appear to be 6 leaked semaphore
    objects")."""
    import json
    proc = _start("--port", "0")
    try:
        url, token, _ = _url(proc)
        req = urllib.request.Request(url + "api/simulate", method="POST",
                                     data=json.dumps({"settings": {"pll.kp_pu": 2.6}}).encode(),
                                     headers={"Content-Type": "application/json",
                                              "Authorization": f"token {token}"})
        with urllib.request.urlopen(req, timeout=20) as r:
            assert r.status == 202
        time.sleep(1.0)
        kids = _children(proc.pid)
        assert kids                                         # the worker process (+ tracker)
    finally:
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, (proc.returncode, err)
    assert "leaked" not in err and "resource_tracker" not in err and "Traceback" not in err, err
    t0 = time.monotonic()
    while any(_alive(k) for k in kids) and time.monotonic() - t0 < 10:
        time.sleep(0.1)
    assert not any(_alive(k) for k in kids)
    assert "stopped" in err


def test_the_printed_url_holds_a_token_and_requests_without_it_are_refused():
    proc = _start("--port", "0")
    try:
        url, token, line = _url(proc)
        with pytest.raises(urllib.error.HTTPError) as err:
            urllib.request.urlopen(url + "api/schema", timeout=20)
        assert err.value.code == 403
        with _get(url + "api/schema", token) as r:
            assert r.status == 200
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.communicate(timeout=30)
    assert proc.returncode == 0


def test_data_dir_must_be_a_directory(tmp_path, capsys):
    assert main(["explore", "--no-browser", "--data-dir", str(tmp_path / "nope")]) == 2
    err = capsys.readouterr().err
    assert "--data-dir" in err and len(err.strip().splitlines()) == 1


def test_explore_other_host_warns():
    proc = _start("--port", "0", "--host", "0.0.0.0")
    try:
        url, token, _ = _url(proc)
        assert url.startswith(f"http://{socket.gethostname()}:")   # not 0.0.0.0 (refused)
        import http.client
        port = int(url.rstrip("/").rpartition(":")[2])
        for host, status in ((f"{socket.gethostname()}:{port}", 200), ("evil.example", 403)):
            conn = http.client.HTTPConnection("127.0.0.1", port, timeout=20)
            conn.request("GET", "/api/schema", headers={"Host": host,
                                                        "Authorization": f"token {token}"})
            assert conn.getresponse().status == status, host
            conn.close()
    finally:
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    assert "warning" in err and "0.0.0.0" in err
    assert proc.returncode == 0


def test_explore_port_in_use_exits_2(capsys):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        port = s.getsockname()[1]
        assert main(["explore", "--no-browser", "--port", str(port)]) == 2
    assert "cannot listen" in capsys.readouterr().err


@pytest.mark.parametrize("argv,reason", [
    (["--port", "70000"], "--port"),
    (["--set", "pll.kp_pu=-1"], "pll.kp_pu"),
    (["--case", "/nonexistent/case.toml"], "does not exist"),
    (["--host", "256.0.0.1"], "--host"),
])
def test_explore_bad_options_exit_2(argv, reason, capsys):
    assert main(["explore", "--no-browser", *argv]) == 2
    err = capsys.readouterr().err
    assert reason in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
