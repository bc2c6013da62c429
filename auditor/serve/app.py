"""The service's HTTP API (FastAPI): upload a log, get a verdict and its reports.

Endpoints (OpenAPI at ``/docs``):

- ``POST /api/audits``: a multipart upload, the ``log`` file plus optional
  ``cueing`` (a preset name), ``scale``, ``model`` and ``suggest``. Answers
  ``202`` with ``{"id", "status", "links", "delete_token"}``; with
  ``?wait=true``, ``200`` with the finished job (or ``202`` still running
  after ``wait_s``). The same log with the same configuration is the job
  already stored (``"deduplicated": true``, no token). Over the size cap:
  ``413``.
- ``GET /api/audits/{id}``: ``{"id", "status", "error", "exit_code",
  "report"}``, ``report`` exactly the JSON of ``auditor check --json``.
- ``GET /api/audits/{id}/report.html``, ``report.md``, ``junit.xml``.
- ``GET /api/audits``: newest first, ``?verdict=&log_sha256=&since=&limit=&offset=``.
- ``DELETE /api/audits/{id}`` with header ``X-Delete-Token``.
- ``GET /healthz``; ``GET /metrics`` (Prometheus text: jobs by state).

Not yet: registered platforms and cueing files, API keys, per-job memory
and time limits, the Dask scheduler, the web page and the recording viewer.
The upload's file name is a label only: nothing the client sends names a
file on the server.
"""

import asyncio
import json
from contextlib import asynccontextmanager
from typing import Annotated

from fastapi import FastAPI, File, Form, HTTPException, Query, Request, UploadFile
from fastapi.responses import FileResponse, JSONResponse, PlainTextResponse

from auditor.batch.plan import load_configs
from auditor.core.errors import AuditorError
from auditor.serve.runner import Runner
from auditor.serve.store import JobStore, UploadTooLarge
from auditor.serve.worker import REPORTS

_MEDIA = {"report.html": "text/html", "report.md": "text/markdown", "junit.xml": "application/xml"}


class _BodyCap:
    """ASGI middleware: a request body over ``max_bytes`` is answered 413 before it is read in full
    (Starlette puts no cap on a body by itself)."""

    def __init__(self, app, max_bytes: int):
        self.app, self.max_bytes = app, max_bytes

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        length = dict(scope.get("headers") or []).get(b"content-length")
        if length is not None and length.isdigit() and int(length) > self.max_bytes:
            return await _too_large(send, self.max_bytes)
        seen = 0

        async def counted():
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.max_bytes:
                    raise _Over()
            return message

        try:
            await self.app(scope, counted, send)
        except _Over:
            await _too_large(send, self.max_bytes)


class _Over(Exception):
    pass


async def _too_large(send, cap: int) -> None:
    body = json.dumps({"detail": f"the upload is over the cap of {cap} bytes (--max-upload-mb)"}).encode()
    await send({"type": "http.response.start", "status": 413, "headers": [(b"content-type", b"application/json")]})
    await send({"type": "http.response.body", "body": body})


def create_app(data_dir, *, workers: int = 2, max_upload_mb: float = 512, wait_s: float = 60.0) -> FastAPI:
    """The service on the data folder ``data_dir``; its runner starts and stops with the app."""
    cap = int(max_upload_mb * (1 << 20))
    store = JobStore(data_dir, max_upload_bytes=cap)
    runner = Runner(store, workers=workers)

    @asynccontextmanager
    async def lifespan(app):
        runner.start()
        yield
        runner.stop()
        store.close()

    app = FastAPI(title="auditor", lifespan=lifespan)
    app.state.store, app.state.runner, app.state.wait_s = store, runner, wait_s
    app.add_api_route("/api/audits", submit, methods=["POST"])
    app.add_api_route("/api/audits", list_jobs, methods=["GET"])
    app.add_api_route("/api/audits/{job_id}", get_job, methods=["GET"])
    app.add_api_route("/api/audits/{job_id}", delete_job, methods=["DELETE"])
    app.add_api_route("/api/audits/{job_id}/{name}", get_file, methods=["GET"])
    app.add_api_route("/healthz", healthz, methods=["GET"])
    app.add_api_route("/metrics", metrics, methods=["GET"], response_class=PlainTextResponse)
    app.add_middleware(_BodyCap, max_bytes=cap + (1 << 20))  # the multipart framing on top of the file
    return app


async def submit(
    request: Request,
    log: Annotated[UploadFile, File(description="the flight log")],
    cueing: Annotated[str | None, Form()] = None,
    scale: Annotated[float, Form()] = 1.0,
    model: Annotated[str, Form()] = "paper",
    suggest: Annotated[bool, Form()] = True,
    wait: bool = False,
):
    """Queue an audit of the uploaded log (see the module doc)."""
    store, runner = request.app.state.store, request.app.state.runner
    try:
        (config,) = load_configs([None], [cueing], model=model, scale=scale, suggest=suggest)
    except AuditorError as e:
        raise HTTPException(400, str(e).splitlines()[0]) from None

    def chunks():
        while block := log.file.read(1 << 20):
            yield block

    try:
        sha, _ = await asyncio.to_thread(store.put_log, chunks())
    except UploadTooLarge as e:
        raise HTTPException(413, str(e)) from None
    settings = {"platform": None, "cueing": cueing, "scale": scale, "model": model, "suggest": suggest}
    job, token, created = store.submit(sha, log.filename or "log", settings, config.hash, config.platform_label)
    runner.wake()
    if wait:
        job = await _wait_for(store, job.id, request.app.state.wait_s)
    body = {**_status(job, runner), "links": _links(job.id)}
    if created:
        body["delete_token"] = token  # only the first upload of a log and configuration holds one
    else:
        body["deduplicated"] = True
    done = job.status in ("done", "error")
    if done and job.exit_code == 2:  # a log check refuses: 400, with check's one line
        return JSONResponse(body, status_code=400)
    return JSONResponse(body, status_code=200 if done else 202)


def get_job(request: Request, job_id: str):
    """The audit's status and, once done, its report (the JSON of ``auditor check --json``)."""
    return _status(_job_or_404(request.app.state.store, job_id), request.app.state.runner)


def get_file(request: Request, job_id: str, name: str):
    """One of the audit's report files (only the service's own names)."""
    if name not in _MEDIA:  # only the service's own file names: never a client's path
        raise HTTPException(404, f"no such report: {name}")
    job = _job_or_404(request.app.state.store, job_id)
    path = request.app.state.runner.results_dir(job.id) / name
    if job.status != "done" or not path.is_file():
        raise HTTPException(404, f"audit {job.id} has no {name} (status {job.status})")
    return FileResponse(path, media_type=_MEDIA[name])


def list_jobs(
    request: Request,
    verdict: str | None = None,
    log_sha256: str | None = None,
    since: float | None = None,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
    offset: Annotated[int, Query(ge=0)] = 0,
):
    """Audits newest first, filtered and paginated."""
    jobs = request.app.state.store.list(verdict=verdict, log_sha256=log_sha256, since=since, limit=limit, offset=offset)
    return {"audits": [{**j.to_dict(), "links": _links(j.id)} for j in jobs], "limit": limit, "offset": offset}


def delete_job(request: Request, job_id: str):
    """Delete an audit: needs the ``X-Delete-Token`` its upload returned."""
    store = request.app.state.store
    _job_or_404(store, job_id)
    if not store.delete(job_id, request.headers.get("x-delete-token")):
        raise HTTPException(403, "a delete needs the X-Delete-Token the upload returned")
    return {"id": job_id, "deleted": True}


def healthz(request: Request):
    return {"status": "ok", "jobs": request.app.state.store.counts()}


def metrics(request: Request) -> str:
    lines = ["# HELP auditor_jobs Audits in the store by state.", "# TYPE auditor_jobs gauge"]
    lines += [f'auditor_jobs{{state="{k}"}} {n}' for k, n in request.app.state.store.counts().items()]
    return "\n".join(lines) + "\n"


def _links(job_id: str) -> dict:
    base = f"/api/audits/{job_id}"
    return {"self": base, "report_html": f"{base}/report.html", "report_md": f"{base}/report.md",
            "junit_xml": f"{base}/junit.xml"}  # fmt: skip


def _status(job, runner) -> dict:
    report = None
    path = runner.results_dir(job.id) / REPORTS["json"]
    if job.status == "done" and path.is_file():
        report = json.loads(path.read_text())
    keys = ("id", "status", "error", "exit_code", "verdict", "log_name", "log_sha256")
    return {**{k: getattr(job, k) for k in keys}, "report": report}


def _job_or_404(store: JobStore, job_id: str):
    job = store.get(job_id)
    if job is None:
        raise HTTPException(404, f"no audit {job_id}")
    return job


async def _wait_for(store: JobStore, job_id: str, wait_s: float):
    loop = asyncio.get_running_loop()
    end = loop.time() + wait_s
    job = store.get(job_id)
    while job is not None and job.status not in ("done", "error") and loop.time() < end:
        await asyncio.sleep(0.1)
        job = store.get(job_id)
    return job
