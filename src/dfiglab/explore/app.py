"""The explorer's ASGI app (Starlette): one HTML page, its assets, JSON endpoints.

Endpoints (all JSON unless said otherwise; a bad request gets a 4xx with ``{"error":
message, "field": dotted key or null}``, the message naming the field and the allowed
range as :class:`~dfiglab.params.ParameterError` gives it):

==========================  ==============================================================
``GET /``                   the page (``static/index.html``)
``GET /static/...``         the page's script and style; ``plotly.min.js`` is served from
                            the installed ``plotly`` package (no CDN: works offline)
``GET /api/schema``         the form (every case field) and the initial settings
``POST /api/views``         ``{"settings": {key: value}}`` -> the live views
``POST /api/case/toml``     ``{"settings": ...}`` -> the case as a TOML file (download)
``POST /api/case/load``     ``{"toml": text}`` -> ``{"settings": ...}`` of that case file
``POST /api/simulate``      ``{"settings": ..., "pll": "continuous"|"sampled"|"symmetrical"}`` -> job id
``GET /api/simulate/{id}``  job state, progress and, when done, the waveform/FFT view
``DELETE /api/simulate/{id}``  cancel
==========================  ==============================================================
"""

from __future__ import annotations

import json
import logging
import tomllib
from contextlib import asynccontextmanager
from importlib import resources
from pathlib import Path
from typing import Any

from starlette.applications import Starlette
from starlette.concurrency import run_in_threadpool
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, Response
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from dfiglab.explore.settings import (
    MAX_BODY_BYTES,
    RequestError,
    case_from_request,
    error_field,
    field_specs,
    flat_settings,
)
from dfiglab.params import PAPER_CASE, Case, ParameterError, case_from_dict, case_to_dict

__all__ = ["create_app", "plotly_js_path"]

log = logging.getLogger("dfiglab.explore")
STATIC = Path(str(resources.files("dfiglab") / "explore" / "static"))


def plotly_js_path() -> Path:
    """``plotly.min.js`` bundled with the installed ``plotly`` Python package."""
    import plotly

    return Path(plotly.__file__).parent / "package_data" / "plotly.min.js"


class _JSON(JSONResponse):
    """JSON that never holds NaN/Infinity (``allow_nan=False``: a slip raises, not leaks)."""

    def render(self, content: Any) -> bytes:
        return json.dumps(content, allow_nan=False, separators=(",", ":")).encode()


def _error(message: str, status: int = 400) -> _JSON:
    return _JSON({"error": message, "field": error_field(message)}, status_code=status)


async def _body(request: Request) -> Any:
    """The JSON body (raises RequestError: too large, not JSON)."""
    length = request.headers.get("content-length")
    if length is not None and (not length.isdigit() or int(length) > MAX_BODY_BYTES):
        raise RequestError(f"request body: larger than {MAX_BODY_BYTES} bytes")
    raw = b""
    async for chunk in request.stream():
        raw += chunk
        if len(raw) > MAX_BODY_BYTES:
            raise RequestError(f"request body: larger than {MAX_BODY_BYTES} bytes")
    try:
        return json.loads(raw.decode("utf-8"), parse_constant=_no_constant)
    except (UnicodeDecodeError, json.JSONDecodeError, ValueError) as exc:
        raise RequestError(f"request body: not valid JSON ({exc})") from None


def _no_constant(name: str):
    raise ValueError(f"{name} is not allowed in JSON")


def create_app(base: Case = PAPER_CASE, jobs=None) -> Starlette:
    """The explorer app for the initial case ``base`` (``--case`` with ``--set`` applied).

    ``jobs`` is a :class:`~dfiglab.explore.jobs.JobManager` (default: a new one, closed
    when the app shuts down).
    """
    from dfiglab.explore.jobs import JobManager
    from dfiglab.explore.views import compute_views

    own_jobs = jobs is None
    jobs = JobManager() if jobs is None else jobs
    schema = {"fields": [s.as_dict() for s in field_specs(base)],
              "settings": flat_settings(base), "case": base.name}

    async def index(request: Request) -> Response:
        return FileResponse(STATIC / "index.html", media_type="text/html")

    async def plotly_js(request: Request) -> Response:
        return FileResponse(plotly_js_path(), media_type="text/javascript")

    async def api_schema(request: Request) -> Response:
        return _JSON(schema)

    async def api_views(request: Request) -> Response:
        try:
            case = case_from_request(await _body(request), base)
        except ParameterError as exc:
            return _error(str(exc))
        try:
            return _JSON(await run_in_threadpool(compute_views, case))
        except ParameterError as exc:                # pragma: no cover (validated above)
            return _error(str(exc))
        except Exception as exc:                     # numerical failure: say so, never 500
            log.exception("views failed")
            return _error(f"could not compute the views for these settings: "
                          f"{type(exc).__name__}: {exc}", 422)

    async def api_case_toml(request: Request) -> Response:
        import tomli_w

        try:
            case = case_from_request(await _body(request), base)
        except ParameterError as exc:
            return _error(str(exc))
        text = tomli_w.dumps(_toml_ready(case_to_dict(case)))
        name = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in case.name) or "case"
        return Response(text, media_type="application/toml", headers={
            "Content-Disposition": f'attachment; filename="{name}.toml"'})

    async def api_case_load(request: Request) -> Response:
        try:
            body = await _body(request)
            if not isinstance(body, dict) or set(body) != {"toml"} or \
                    not isinstance(body["toml"], str):
                raise RequestError('request body: expected {"toml": "<case file text>"}')
            try:
                data = tomllib.loads(body["toml"])
            except tomllib.TOMLDecodeError as exc:
                raise RequestError(f"case file: not valid TOML: {exc}") from None
            except RecursionError:
                raise RequestError("case file: tables or arrays nested too deeply") from None
            except ValueError as exc:     # e.g. an integer of more than 4300 digits
                raise RequestError(f"case file: a value cannot be read "
                                   f"({str(exc).splitlines()[0][:100]})") from None
            case = case_from_dict(data)
        except ParameterError as exc:
            return _error(str(exc))
        return _JSON({"settings": flat_settings(case), "case": case.name})

    async def api_simulate(request: Request) -> Response:
        from dfiglab.explore.simulation import PatternOptions, fig9_pattern

        try:
            body = await _body(request)
            pll = body.get("pll", "continuous") if isinstance(body, dict) else None
            if isinstance(body, dict):
                body = {k: v for k, v in body.items() if k != "pll"}
            case = case_from_request(body, base)
            if not isinstance(pll, str):
                raise RequestError("pll: expected 'continuous', 'sampled' or 'symmetrical'")
            opts = PatternOptions(pll=pll)
            await run_in_threadpool(fig9_pattern, case, opts)   # refuse before it starts
        except ParameterError as exc:
            return _error(str(exc))
        job = jobs.submit(case_to_dict(case), {"pll": opts.pll})
        return _JSON(job.as_dict(with_result=False), status_code=202)

    async def api_job(request: Request) -> Response:
        job_id = request.path_params["job_id"]
        state = jobs.get(job_id) if request.method == "GET" else jobs.cancel(job_id)
        if state is None:
            return _error(f"job: no simulation job {job_id!r} (finished jobs are kept for "
                          f"the last few runs only)", 404)
        return _JSON(state)

    @asynccontextmanager
    async def lifespan(app):
        yield
        if own_jobs:
            jobs.close()

    routes = [
        Route("/", index),
        Route("/static/plotly.min.js", plotly_js),
        Mount("/static", StaticFiles(directory=STATIC), name="static"),
        Route("/api/schema", api_schema),
        Route("/api/views", api_views, methods=["POST"]),
        Route("/api/case/toml", api_case_toml, methods=["POST"]),
        Route("/api/case/load", api_case_load, methods=["POST"]),
        Route("/api/simulate", api_simulate, methods=["POST"]),
        Route("/api/simulate/{job_id}", api_job, methods=["GET", "DELETE"]),
    ]
    app = Starlette(routes=routes, lifespan=lifespan)
    app.state.jobs = jobs
    return app


def _toml_ready(d: dict[str, Any]) -> dict[str, Any]:
    """case_to_dict writes inf as "inf" inside the sections; write it back as the TOML
    float inf (the name stays a string whatever it says)."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict):
            v = {kk: float(vv) if vv in ("inf", "-inf") else vv for kk, vv in v.items()}
        out[k] = v
    return out
