"""Property-based test of the explorer's whole HTTP API (Hypothesis): random methods,
paths, Host/Origin/token/content-type headers and bodies (random JSON, deep nesting,
random bytes). Whatever arrives: never a 5xx, every JSON answer strict (no NaN/Infinity)
with a one-line error when refused, and the access rules hold in their order (Host, token,
Origin, content type), checked against a model of them written here."""

from __future__ import annotations

import json

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dfiglab.explore.app import create_app
from dfiglab.explore.settings import flat_settings
from dfiglab.params import PAPER_CASE
from tests.explore_support import BASE_URL, StubJobs, TestClient

TOKEN = "prop-token-0123456789abcdef"
PATHS = ["/", "/api/schema", "/api/views", "/api/case/toml", "/api/case/load",
         "/api/simulate", "/api/simulate/job1", "/api/simulate/../../etc/passwd",
         "/static/explorer.js", "/static/../app.py", "/nope", "/api/views/",
         "/network", "/api/network/schema", "/api/network/views", "/static/network.js"]
NOT_JSON_OK = {"/", "/static/explorer.js", "/api/case/toml", "/network"}
"""Paths whose 200 answer is not JSON (the page, a script, the TOML download)."""


@pytest.fixture(scope="module")
def client():
    with TestClient(create_app(jobs=StubJobs(accept=True), token=TOKEN), base_url=BASE_URL,
                    follow_redirects=False) as c:
        yield c


_keys = st.one_of(st.sampled_from(sorted(flat_settings(PAPER_CASE))), st.text(max_size=12))
_scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**9, 10**9),
                     st.floats(allow_nan=False, allow_infinity=False),
                     st.text(max_size=20), st.sampled_from(["inf", "gz1", "continuous"]))
_json = st.recursive(_scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=3), st.dictionaries(st.one_of(_keys, st.text(max_size=6)),
                                                 inner, max_size=3)), max_leaves=12)
_bodies = st.one_of(
    _json.map(lambda v: json.dumps(v).encode()),
    st.fixed_dictionaries({"settings": st.dictionaries(_keys, _scalars, max_size=4)},
                          optional={"pll": _scalars}).map(lambda v: json.dumps(v).encode()),
    st.fixed_dictionaries({"toml": st.text(max_size=80)}).map(lambda v: json.dumps(v).encode()),
    st.fixed_dictionaries({"set": st.lists(st.one_of(
        st.sampled_from(["line.export.series_compensation=0.3", "turbine.*.pll.kp_pu=2",
                         "turbine.T1.case=/etc/passwd", "network.f1_hz=nan", "bus.x=1"]),
        st.text(max_size=30)), max_size=3)}, optional={"file": st.one_of(
            st.text(max_size=20), st.sampled_from(["../../etc/passwd", "/etc/passwd",
                                                    "farm.toml"]))}).map(
        lambda v: json.dumps(v).encode()),
    st.integers(1, 3000).map(lambda n: b"[" * n + b"]" * n),
    st.integers(1, 3000).map(lambda n: b'{"settings":' * n),
    st.binary(max_size=64))
_hosts = st.sampled_from(["127.0.0.1:8765", "localhost:8765", "[::1]:8765", "evil.example",
                          "127.0.0.1.evil.example:8765", ""])
_auth = st.sampled_from(["right", "wrong", "none", "cookie"])
_origins = st.sampled_from([None, BASE_URL, "http://evil.example", "null"])
_ctypes = st.sampled_from([None, "application/json", "application/json; charset=utf-8",
                           "text/plain", "application/x-www-form-urlencoded"])


def _expected_refusal(host, auth, origin, ctype, method):
    """The access rules of dfiglab.explore.security, in their order (None = passes)."""
    if host.rpartition(":")[0].strip("[]") not in ("127.0.0.1", "localhost", "::1"):
        return 403
    if auth not in ("right", "cookie"):
        return 403
    if method not in ("GET", "HEAD") and origin not in (None, f"http://{host}"):
        return 403
    if method == "POST" and (ctype or "").partition(";")[0] != "application/json":
        return 415
    return None


@settings(max_examples=150, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(method=st.sampled_from(["GET", "POST", "POST", "POST", "DELETE", "PUT", "HEAD"]),
       path=st.sampled_from(PATHS), host=_hosts, auth=_auth, origin=_origins, ctype=_ctypes,
       body=_bodies)
def test_any_request_gets_a_strict_answer_and_the_access_rules_hold(
        client, method, path, host, auth, origin, ctype, body):
    headers = {"Host": host}
    if auth == "right":
        headers["Authorization"] = f"token {TOKEN}"
    elif auth == "wrong":
        headers["Authorization"] = "token not-the-token-0123456789"
    cookies = {}
    if auth == "cookie":
        cookies[client.app.state.policy.cookie_name] = TOKEN
    if origin is not None:
        headers["Origin"] = origin
    if ctype is not None:
        headers["Content-Type"] = ctype
    client.cookies.clear()
    for k, v in cookies.items():
        client.cookies.set(k, v)
    r = client.request(method, path, headers=headers,
                       content=body if method in ("POST", "PUT", "DELETE") else None)
    assert r.status_code < 500, (method, path, r.status_code, r.text[:300])
    refusal = _expected_refusal(host, auth, origin, ctype, method)
    if refusal is not None:
        assert r.status_code == refusal, (method, path, headers, r.status_code, r.text[:200])
    if method == "HEAD" or 300 <= r.status_code < 400:      # e.g. /api/views/ -> /api/views
        return
    if r.status_code == 200 and path in NOT_JSON_OK:
        assert "json" not in r.headers["content-type"]
        return
    if path.startswith("/static") and r.status_code == 200:
        return
    d = json.loads(r.text, parse_constant=lambda name: pytest.fail(f"{name} in JSON"))
    if r.status_code >= 400:
        assert isinstance(d["error"], str) and d["error"] and "\n" not in d["error"]
        assert "Traceback" not in r.text
