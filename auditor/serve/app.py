"""The service's HTTP API (FastAPI): upload a log, get a verdict, its reports and its recording.

Endpoints (OpenAPI at ``/docs``; the scope each needs when the config has API keys):

- ``POST /api/audits`` (write): a multipart upload, the ``log`` file plus
  optional ``platform`` and ``cueing`` (a registered name, a cueing preset,
  or an uploaded TOML file), ``perception`` (a shipped perception set's
  name or an uploaded TOML file), ``scale``, ``model`` and ``suggest``. Answers
  ``202`` with ``{"id", "status", "links", "delete_token"}``; with
  ``?wait=true``, ``200`` with the finished job
  (``202`` if it is still running after ``?timeout=`` s, at most the
  config's ``wait_s``). A log ``check`` refuses is ``400`` with its one
  line. The same log with the same configuration is the job already stored
  (``"deduplicated": true``, no token). Over the size cap: ``413``.
- ``GET /api/audits/{id}`` (read): ``{"id", "status", "error", "exit_code",
  "verdict", ..., "report"}``, ``report`` exactly the JSON of ``auditor
  check --json``.
- ``GET /api/audits/{id}/report.md``, ``junit.xml`` (read); ``report.html``
  and ``recording.rrd`` are drawn when first asked for (the request waits
  for them up to ``wait_s``, else answers ``202`` with ``Retry-After``).
- ``GET /api/audits`` (read): newest first, ``?verdict=&status=&platform=
  &log_sha256=&since=&until=&limit=&offset=``; dates as ISO 8601 or seconds
  since the epoch.
- ``DELETE /api/audits/{id}``: the ``X-Delete-Token`` its upload returned,
  or an admin key.
- ``GET /api/platforms``, ``GET /api/cueings`` (read); ``POST`` to either
  (admin) registers a validated TOML under a name; ``GET
  /api/platforms/{name}`` gives its TOML.
- ``GET /healthz``; ``GET /metrics`` (Prometheus text: jobs by state, the
  queue, busy workers, audit durations).

Nothing the client sends names a file on the server: logs and TOMLs are
stored under their SHA-256, results under the job's random id; an upload's
file name is a label only.
"""

import asyncio
import contextlib
import json
import math
import tomllib
from contextlib import asynccontextmanager
from dataclasses import replace
from datetime import UTC, datetime
from typing import Annotated, NamedTuple

from fastapi import Depends, FastAPI, HTTPException, Query, Request
from fastapi.responses import FileResponse, JSONResponse, PlainTextResponse
from starlette.datastructures import UploadFile

from auditor.batch.plan import load_configs
from auditor.core.errors import AuditorError, ConfigError
from auditor.core.models import MODELS
from auditor.platform.config import platform_from_dict
from auditor.serve.config import NAME, SCOPES, ServeConfig
from auditor.serve.job import ConfigFile, JobConfig, JobStatus
from auditor.serve.runner import Runner
from auditor.serve.store import DURATION_BUCKETS, JobStore
from auditor.serve.upload import SmallFile, StoredLog, read_form
from auditor.serve.worker import HTML, RECORDING, REPORTS
from cueing import params_from_dict, presets
from perception import params_from_dict as perception_from_dict
from perception import perception_sets

_MEDIA = {HTML: "text/html", "report.md": "text/markdown", "junit.xml": "application/xml",
          RECORDING: "application/octet-stream"}  # fmt: skip

#: Form fields of ``POST /api/audits``.
FIELDS = ("log", "platform", "cueing", "perception", "scale", "model", "suggest", "with_optimal")

#: The largest platform, cueing or perception TOML accepted (they are a few kB).
MAX_TOML_BYTES = 1 << 20

#: The cookie the web page keeps an API key in (HttpOnly), for browsers that cannot send a header.
COOKIE = "auditor_key"

_ALL = frozenset(SCOPES["admin"])


class Caller(NamedTuple):
    """Who sent a request: the API key's name (None without keys) and its scopes."""

    name: str | None
    scopes: frozenset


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


def create_app(data_dir, config: ServeConfig | None = None, *, scheduler: str | None = None, **overrides) -> FastAPI:
    """The service on the data folder ``data_dir``; its runner starts and stops with the app.

    Parameters
    ----------
    data_dir : str or Path
        Jobs, blobs and results (created if missing).
    config : ServeConfig, optional
        From ``--config`` (default: the embedded defaults).
    scheduler : str, optional
        A Dask scheduler to run the audits on instead of local processes.
    **overrides
        Fields of ``config`` to replace (``workers=1``, ``max_upload_mb=2``...).

    Raises
    ------
    ConfigError
        A platform or cueing file of the config that cannot be read or is invalid.
    """
    from auditor.serve.web import add_pages

    config = replace(config or ServeConfig(), **overrides)
    cap = int(config.max_upload_mb * (1 << 20))
    store = JobStore(data_dir, max_upload_bytes=cap)
    _register_config_files(store, config)
    runner = Runner(store, workers=config.workers, scheduler=scheduler, limits=config.limits)

    @asynccontextmanager
    async def lifespan(app):
        app.state.waiters = _Waiters(asyncio.get_running_loop())
        runner.listeners.append(app.state.waiters.changed)
        runner.start()
        yield
        runner.stop()
        store.close()

    app = FastAPI(title="auditor", summary="Can this flight be replayed on this motion platform?", lifespan=lifespan)
    app.state.store, app.state.runner, app.state.config = store, runner, config
    app.add_api_route("/api/audits", submit, methods=["POST"], openapi_extra=_SUBMIT_DOC, status_code=202)
    app.add_api_route("/api/audits", list_jobs, methods=["GET"])
    app.add_api_route("/api/audits/{job_id}", get_job, methods=["GET"])
    app.add_api_route("/api/audits/{job_id}", delete_job, methods=["DELETE"])
    app.add_api_route("/api/audits/{job_id}/{name}", get_file, methods=["GET"])
    for kind in ("platform", "cueing"):
        app.add_api_route(f"/api/{kind}s", _lister(kind), methods=["GET"], name=f"list_{kind}s")
        app.add_api_route(f"/api/{kind}s", _registrar(kind), methods=["POST"], name=f"register_{kind}",
                          openapi_extra=_REGISTER_DOC, status_code=201)  # fmt: skip
        app.add_api_route(f"/api/{kind}s/{{name}}", _getter(kind), methods=["GET"], name=f"get_{kind}")
    app.add_api_route("/healthz", healthz, methods=["GET"])
    app.add_api_route("/metrics", metrics, methods=["GET"], response_class=PlainTextResponse)
    # the pages reach the API's caller, upload and cookie through the app, not by importing this module
    app.state.caller, app.state.accept_upload, app.state.cookie = caller, accept_upload, COOKIE
    add_pages(app)
    app.add_exception_handler(AuditorError, _refused)
    app.add_middleware(_BodyCap, max_bytes=cap + (1 << 20))  # the multipart framing on top of the file
    return app


# --- who may do what -----------------------------------------------------------------------------


def caller(request: Request) -> Caller:
    """The request's API key (``Authorization: Bearer`` or the page's cookie); 401 when keys are
    configured and none of them is given. Without keys every caller may do everything (the
    service then listens on this machine only)."""
    config: ServeConfig = request.app.state.config
    if not config.keys:
        return Caller(None, _ALL)
    header = request.headers.get("authorization", "")
    secret = header[7:].strip() if header[:7].lower() == "bearer " else request.cookies.get(COOKIE)
    key = config.key_for(secret)
    if key is None:
        why = "an API key is needed (Authorization: Bearer KEY)" if not secret else "that API key is not known"
        raise HTTPException(401, why, headers={"WWW-Authenticate": "Bearer"})
    return Caller(key.name, key.scopes)


def need(scope: str):
    """A FastAPI dependency: the caller, who must hold ``scope`` (403 otherwise)."""

    def check(request: Request) -> Caller:
        who = caller(request)
        if scope not in who.scopes:
            raise HTTPException(403, f"the key {who.name} has no {scope} scope")
        return who

    return Depends(check)


Reader = Annotated[Caller, need("read")]
Writer = Annotated[Caller, need("write")]
Admin = Annotated[Caller, need("admin")]


# --- audits --------------------------------------------------------------------------------------


async def submit(request: Request, who: Writer, wait: bool = False, timeout: float | None = None):
    """Queue an audit of the uploaded log (see the module doc for the form)."""
    job, token, created = await accept_upload(request, who)
    if wait:
        limit = request.app.state.config.wait_s
        job = await _wait_for(request, job.id, limit if timeout is None else min(max(timeout, 0.0), limit))
    body = {**_status(job, request.app.state.runner), "links": _links(job.id)}
    if created:
        body["delete_token"] = token  # only the first upload of a log and configuration holds one
    else:
        body["deduplicated"] = True
    done = job.status in (JobStatus.DONE, JobStatus.ERROR)
    if done and job.exit_code == 2:  # a log check refuses: 400, with check's one line
        return JSONResponse(body, status_code=400)
    return JSONResponse(body, status_code=200 if done else 202)


async def accept_upload(request: Request, who: Caller):
    """Read the upload's form (the log streamed into its blob), resolve its configuration and queue
    the job: ``(job, delete_token, created)``, as :meth:`JobStore.submit`. 400 or 413 when refused."""
    store = request.app.state.store
    form = await read_form(request, store, fields=FIELDS, max_part_bytes=MAX_TOML_BYTES)
    form = {k: v for k, v in form.items() if v != ""}
    log = form.get("log")
    if not isinstance(log, StoredLog):
        raise HTTPException(400, "the upload needs its log as the file field `log`")
    job_config, label, key = _resolve_form(store, form)
    job, token, created = store.submit(log.sha256, log.filename, job_config, key, label, by=who.name)
    request.app.state.runner.wake()
    return job, token, created


def _resolve_form(store: JobStore, form: dict) -> tuple[JobConfig, str, str]:
    """The job's configuration, its platform label and its dedup key, from the form; 400 on
    anything wrong, with one line (a ConfigError of :class:`JobConfig` is answered 400 by :func:`_refused`)."""
    try:
        scale = float(form.get("scale") or 1.0)
    except ValueError:
        raise HTTPException(400, f"scale must be a number > 0, got {form.get('scale')!r}") from None
    # checked before any uploaded TOML is stored
    checked = JobConfig(
        scale=scale,
        model=str(form.get("model") or MODELS[0]),
        suggest=_flag(form, "suggest"),
        with_optimal=_flag(form, "with_optimal", default=False),
    )
    kinds = ("platform", "cueing", "perception")
    platform, cueing, perception = (_resolve_toml(store, kind, form.get(kind)) for kind in kinds)
    config = replace(checked, platform=platform, cueing=cueing, perception=perception).located(store.config_path)
    sources = [f.source for f in (config.platform, config.cueing, config.perception)]
    (resolved,) = load_configs([sources[0]], [sources[1]], model=config.model, scale=config.scale,
                               suggest=config.suggest, perception=sources[2],
                               with_optimal=config.with_optimal)  # fmt: skip
    return config, config.platform.label, resolved.hash


def _flag(form, name: str, default: bool = True) -> bool:
    value = form.get(name)
    if value is None or value == "":
        return default
    text = str(value).strip().lower()
    if text in ("1", "true", "yes", "on"):
        return True
    if text in ("0", "false", "no", "off"):
        return False
    raise HTTPException(400, f"{name} must be true or false, got {value!r}")


def _resolve_toml(store: JobStore, kind: str, value) -> ConfigFile:
    """A form's ``platform``, ``cueing`` or ``perception``: a stored TOML (uploaded or registered), a
    built-in by name (a cueing preset, a perception set), or the default."""
    if value is None or value == "":
        return ConfigFile()
    if isinstance(value, SmallFile):
        sha = _store_toml(store, kind, value.data, f"upload:{value.filename or kind}")
        return ConfigFile(sha256=sha, label=f"upload:{sha[:12]}")
    name = str(value)
    known = store.lookup(kind, name)
    if known is not None:
        return ConfigFile(sha256=known, label=name)
    builtin = _builtin(kind)
    if name in builtin:
        return ConfigFile(load=name, label=name)
    known = ", ".join([r["name"] for r in store.registered(kind)] + builtin) or "none"
    raise HTTPException(400, f"no registered {kind} named {name!r} (registered: {known}; or upload a TOML file)")


def _builtin(kind: str) -> list[str]:
    """The names a ``kind`` takes without a file: the cueing presets, the shipped perception sets."""
    return presets() if kind == "cueing" else perception_sets() if kind == "perception" else []


def _store_toml(store: JobStore, kind: str, data: bytes, label: str) -> str:
    """Validate a platform, cueing or perception TOML as ``check`` would read it, store it, return its SHA-256;
    ConfigError with one line for one it refuses (a request answers it 400: :func:`_refused`)."""
    if len(data) > MAX_TOML_BYTES:
        raise ConfigError(f"{label}: a {kind} file is at most {MAX_TOML_BYTES} bytes")
    try:
        parsed = tomllib.loads(data.decode("utf-8"))
        if kind == "platform":
            platform_from_dict(parsed, source=label)
        elif kind == "perception":
            perception_from_dict(parsed, label)
        else:
            params_from_dict(parsed, label)
    except UnicodeDecodeError:
        raise ConfigError(f"{label}: not a TOML {kind} file (not UTF-8 text)") from None
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{label}: not a valid TOML file ({e})") from None
    except AuditorError as e:
        raise ConfigError(f"{label}: {str(e).splitlines()[0]}") from None
    return store.put_config(data)


def _refused(request: Request, e: Exception) -> JSONResponse:
    """An AuditorError while serving a request is the client's input refused, as ``check`` would: 400
    with its first line."""
    return JSONResponse({"detail": str(e).splitlines()[0] if str(e) else type(e).__name__}, status_code=400)


def get_job(request: Request, job_id: str, who: Reader):
    """The audit's status and, once done, its report (the JSON of ``auditor check --json``)."""
    return _status(_job_or_404(request.app.state.store, job_id), request.app.state.runner)


async def get_file(request: Request, job_id: str, name: str, who: Reader, wait: bool = True):
    """One of the audit's report files, or its recording (only the service's own names).

    The HTML report and the recording are drawn when first asked for: the
    request waits for them (up to the config's ``wait_s``; ``?wait=false``
    not at all), else answers 202 with ``Retry-After``.
    """
    if name not in _MEDIA:  # only the service's own file names: never a client's path
        raise HTTPException(404, f"no such report: {name}")
    store = request.app.state.store
    job = _job_or_404(store, job_id)
    path = request.app.state.runner.results_dir(job.id) / name
    if job.status != JobStatus.DONE:
        raise HTTPException(404, f"audit {job.id} has no {name} (status {job.status})")
    if name in (HTML, RECORDING) and not path.is_file():
        job = store.request_artifacts(job.id)
        request.app.state.runner.wake()
        if wait:
            job = await _wait_for(request, job_id, request.app.state.config.wait_s, drawn=True)
        if job is None:
            raise HTTPException(404, f"no audit {job_id}")
        if job.artifacts == JobStatus.ERROR:
            raise HTTPException(503, f"audit {job.id}: its {name} could not be drawn: {job.artifacts_error}")
        if job.artifacts != JobStatus.DONE or not path.is_file():
            return JSONResponse({"id": job.id, "status": "drawing", "detail": f"{name} is being drawn"},
                                status_code=202, headers={"Retry-After": "2"})  # fmt: skip
    if not path.is_file():
        raise HTTPException(404, f"audit {job.id} has no {name}")
    download = f"{job.id}.rrd" if name == RECORDING else None
    return FileResponse(path, media_type=_MEDIA[name], filename=download)


def list_jobs(
    request: Request,
    who: Reader,
    verdict: str | None = None,
    status: str | None = None,
    platform: str | None = None,
    log_sha256: str | None = None,
    since: str | None = None,
    until: str | None = None,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
    offset: Annotated[int, Query(ge=0)] = 0,
):
    """Audits newest first, filtered and paginated (``next_offset`` is null on the last page)."""
    jobs = request.app.state.store.list(
        verdict=verdict, status=status, platform=platform, log_sha256=log_sha256, since=_when(since, "since"),
        until=_when(until, "until"), limit=limit + 1, offset=offset,
    )  # fmt: skip
    more = len(jobs) > limit
    return {"audits": [{**j.to_dict(), "links": _links(j.id)} for j in jobs[:limit]], "limit": limit,
            "offset": offset, "next_offset": offset + limit if more else None}  # fmt: skip


def _when(text: str | None, name: str) -> float | None:
    """A date of the list's filters: seconds since the epoch, or ISO 8601 (UTC unless it says)."""
    if text is None or text == "":
        return None
    try:
        value = float(text)
    except ValueError:
        try:
            when = datetime.fromisoformat(text)
        except ValueError:
            raise HTTPException(400, f"{name} must be a date (ISO 8601) or seconds since the epoch") from None
        return (when if when.tzinfo else when.replace(tzinfo=UTC)).timestamp()
    if not math.isfinite(value):
        raise HTTPException(400, f"{name} must be a finite number of seconds")
    return value


def delete_job(request: Request, job_id: str):
    """Delete an audit: needs the ``X-Delete-Token`` its upload returned, or an admin key."""
    store = request.app.state.store
    _job_or_404(store, job_id)
    token = request.headers.get("x-delete-token")
    admin = False
    if token is None:  # an admin key; without keys a delete always needs its token
        who = caller(request)
        admin = who.name is not None and "admin" in who.scopes
    if not store.delete(job_id, token, admin=admin):
        raise HTTPException(403, "a delete needs the X-Delete-Token the upload returned, or an admin key")
    return {"id": job_id, "deleted": True}


# --- registered platforms and cueings ------------------------------------------------------------


def _register_config_files(store: JobStore, config: ServeConfig) -> None:
    """Register the config file's platforms and cueings (validated; they replace names the API set)."""
    for kind, files in (("platform", config.platforms), ("cueing", config.cueings)):
        for name, path in files.items():
            if kind == "cueing" and name in presets():
                raise ConfigError(f"[cueings] {name}: the name of a built-in preset")
            try:
                data = path.read_bytes()
            except OSError as e:
                raise ConfigError(f"[{kind}s] {name}: {path}: {e.strerror or e}") from None
            try:
                sha = _store_toml(store, kind, data, str(path))
            except ConfigError as e:
                raise ConfigError(f"[{kind}s] {name}: {e}") from None
            store.register(kind, name, sha, "config", replace=True)


def _lister(kind: str):
    def listing(request: Request, who: Reader):
        rows = [{**r, "links": {"toml": f"/api/{kind}s/{r['name']}"}} for r in request.app.state.store.registered(kind)]
        if kind == "cueing":
            rows += [{"name": p, "origin": "preset"} for p in presets()]
        return {f"{kind}s": rows, "default": "embedded Table 1 platform" if kind == "platform" else "built-in tuning"}

    listing.__doc__ = f"The registered {kind}s" + (" and the built-in presets." if kind == "cueing" else ".")
    return listing


def _registrar(kind: str):
    async def register(request: Request, who: Admin):
        form = await request.form(max_files=1, max_fields=3, max_part_size=MAX_TOML_BYTES)
        try:
            name, file = form.get("name"), form.get("file")
            again = _flag(form, "replace") if "replace" in form else False
            if not isinstance(name, str) or not NAME.match(name):
                raise HTTPException(400, "name: letters, digits, '.', '_' or '-' (64 at most)")
            if not isinstance(file, UploadFile):
                raise HTTPException(400, f"the {kind} TOML goes in the file field `file`")
            if kind == "cueing" and name in presets():
                raise HTTPException(409, f"{name} is a built-in preset")
            store = request.app.state.store
            if any(r["name"] == name and r["origin"] == "config" for r in store.registered(kind)):
                raise HTTPException(409, f"{name} is set by the service's config file")
            sha = _store_toml(store, kind, await file.read(MAX_TOML_BYTES + 1), name)
            if not store.register(kind, name, sha, f"api:{who.name or 'local'}", replace=again):
                raise HTTPException(409, f"a {kind} named {name} is registered (send replace=true to replace it)")
        finally:
            await form.close()
        return JSONResponse({"name": name, "sha256": sha, "kind": kind}, status_code=201)

    register.__doc__ = f"Register a validated {kind} TOML under ``name`` (admin): multipart ``name``, ``file``."
    return register


def _getter(kind: str):
    def toml(request: Request, name: str, who: Reader):
        store = request.app.state.store
        sha = store.lookup(kind, name)
        if sha is None:
            raise HTTPException(404, f"no registered {kind} named {name}")
        return PlainTextResponse(store.config_path(sha).read_text("utf-8"), media_type="application/toml")

    toml.__doc__ = f"The TOML of a registered {kind}."
    return toml


# --- health and metrics --------------------------------------------------------------------------


def healthz(request: Request):
    """Up, with the jobs by state."""
    return {"status": "ok", "jobs": request.app.state.store.counts()}


def metrics(request: Request) -> str:
    """Prometheus text: jobs by state, the queue, the workers, and the audits' durations."""
    store, pool = request.app.state.store, request.app.state.runner.pool
    counts = store.counts()
    lines = ["# HELP auditor_jobs Audits in the store by state.", "# TYPE auditor_jobs gauge"]
    lines += [f'auditor_jobs{{state="{k}"}} {n}' for k, n in counts.items()]
    lines += ["# HELP auditor_queue_length Audits waiting for a worker.", "# TYPE auditor_queue_length gauge",
              f"auditor_queue_length {counts['queued']}",
              "# HELP auditor_workers Audits the workers can run at once.", "# TYPE auditor_workers gauge",
              f"auditor_workers {pool.size}",
              "# HELP auditor_workers_busy Audits running now.", "# TYPE auditor_workers_busy gauge",
              f"auditor_workers_busy {len(pool.running())}"]  # fmt: skip
    under, n, total = store.durations()
    lines += ["# HELP auditor_audit_seconds Wall time of each audit in its worker.",
              "# TYPE auditor_audit_seconds histogram"]  # fmt: skip
    lines += [f'auditor_audit_seconds_bucket{{le="{b:g}"}} {c}' for b, c in zip(DURATION_BUCKETS, under)]
    lines += [f'auditor_audit_seconds_bucket{{le="+Inf"}} {n}', f"auditor_audit_seconds_sum {total:.6g}",
              f"auditor_audit_seconds_count {n}"]  # fmt: skip
    return "\n".join(lines) + "\n"


# --- helpers -------------------------------------------------------------------------------------


def _links(job_id: str) -> dict:
    base = f"/api/audits/{job_id}"
    return {"self": base, "page": f"/audits/{job_id}", "report_html": f"{base}/{HTML}",
            "report_md": f"{base}/report.md", "junit_xml": f"{base}/junit.xml", "recording": f"{base}/{RECORDING}",
            "viewer": f"/audits/{job_id}/view"}  # fmt: skip


def _status(job, runner) -> dict:
    report = None
    path = runner.results_dir(job.id) / REPORTS["json"]
    if job.status == JobStatus.DONE and path.is_file():
        report = json.loads(path.read_text())
    keys = ("id", "status", "error", "exit_code", "verdict", "log_name", "log_sha256", "platform", "created",
            "finished", "seconds", "attempts")  # fmt: skip
    return {**{k: getattr(job, k) for k in keys}, "report": report}


def _job_or_404(store: JobStore, job_id: str):
    job = store.get(job_id)
    if job is None:
        raise HTTPException(404, f"no audit {job_id}")
    return job


class _Waiters:
    """Requests waiting on a job, woken as soon as the runner records something about it (instead
    of each polling the store: eight waiting clients polling every 50 ms cost a few per cent of a
    core that the audits need)."""

    def __init__(self, loop: asyncio.AbstractEventLoop):
        self.loop = loop
        self.events: dict[str, set[asyncio.Event]] = {}

    def changed(self, job_id: str) -> None:
        """From the runner's thread."""
        self.loop.call_soon_threadsafe(self._wake, job_id)

    def _wake(self, job_id: str) -> None:
        for event in self.events.get(job_id, ()):
            event.set()

    def register(self, job_id: str) -> asyncio.Event:
        event = asyncio.Event()
        self.events.setdefault(job_id, set()).add(event)
        return event

    def forget(self, job_id: str, event: asyncio.Event) -> None:
        waiting = self.events.get(job_id, set())
        waiting.discard(event)
        if not waiting:
            self.events.pop(job_id, None)


async def _wait_for(request: Request, job_id: str, wait_s: float, drawn: bool = False):
    """The job once it has ended (or its drawings have, with ``drawn``), or as it is after ``wait_s``."""
    store, waiters = request.app.state.store, request.app.state.waiters
    loop = asyncio.get_running_loop()
    end = loop.time() + wait_s

    def pending(job) -> bool:
        if drawn:
            return job.artifacts in (JobStatus.QUEUED, JobStatus.RUNNING)
        return job.status not in (JobStatus.DONE, JobStatus.ERROR)

    while True:
        event = waiters.register(job_id)  # before the look, so that no change falls between the two
        try:
            job = store.get(job_id)
            left = end - loop.time()
            if job is None or not pending(job) or left <= 0:
                return job
            with contextlib.suppress(TimeoutError):  # look again at least each second (another process)
                await asyncio.wait_for(event.wait(), min(left, 1.0))
        finally:
            waiters.forget(job_id, event)


def _multipart(required: list[str], properties: dict) -> dict:
    """The OpenAPI of a multipart body read by hand (FastAPI cannot infer it)."""
    schema = {"type": "object", "required": required, "properties": properties}
    return {"requestBody": {"required": True, "content": {"multipart/form-data": {"schema": schema}}}}


_SUBMIT_DOC = _multipart(["log"], {
    "log": {"type": "string", "format": "binary", "description": "the flight log"},
    "platform": {"description": "a registered platform's name, or a platform TOML file"},
    "cueing": {"description": "a registered cueing's name, a preset, or a cueing TOML file"},
    "perception": {"description": "a perception set's name (default bruschetta-benson), or a perception TOML file"},
    "scale": {"type": "number", "default": 1.0, "description": "cue scale, > 0"},
    "model": {"type": "string", "enum": list(MODELS), "default": MODELS[0]},
    "suggest": {"type": "boolean", "default": True, "description": "search the largest safe scale"},
    "with_optimal": {"type": "boolean", "default": False,
                     "description": "also solve the optimal cueing's reference (fidelity.optimal)"},
})  # fmt: skip

_REGISTER_DOC = _multipart(["name", "file"], {
    "name": {"type": "string", "pattern": NAME.pattern},
    "file": {"type": "string", "format": "binary", "description": "the TOML file"},
    "replace": {"type": "boolean", "default": False},
})  # fmt: skip
