"""The service's web page: server-rendered HTML (Jinja2), no JavaScript of its own.

- ``/``: the audits, newest first, with verdict badges, filters (verdict,
  status, platform, log hash) and pages; the upload form above them.
- ``POST /upload``: the form's target; on success it redirects to the audit's
  page, on a refusal it shows the page again with the one-line reason.
- ``/audits/{id}``: status (reloading itself every second until the audit
  ends), the verdict and headline numbers, the report files, the recording,
  a link that opens it in Rerun's web viewer, and the HTML report itself
  (drawn when first shown: the frame's request waits for it).
- ``/audits/{id}/view``: Rerun's web viewer on the audit's recording,
  served from ``/viewer/`` (:mod:`auditor.serve.viewer`).
- ``/login``: with API keys configured, a browser gives its key here once; it
  is kept in an HttpOnly cookie.
"""

import asyncio
import json
import time
from pathlib import Path
from urllib.parse import quote, urlencode

from fastapi import FastAPI, HTTPException, Request
from fastapi.responses import FileResponse, HTMLResponse, RedirectResponse, Response
from fastapi.templating import Jinja2Templates

from auditor.core.errors import AuditorError
from auditor.serve.job import JobStatus
from auditor.serve.store import STATUSES
from auditor.serve.worker import HTML, RECORDING, REPORTS
from auditor.version import __version__
from cueing import presets
from perception import perception_sets

TEMPLATES = Jinja2Templates(directory=str(Path(__file__).with_name("templates")))
TEMPLATES.env.filters["datetime"] = lambda t: time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime(t))

PAGE_SIZE = 25


def add_pages(app: FastAPI) -> None:
    """Add the page's routes to the service's app."""
    app.add_api_route("/", index, methods=["GET"], include_in_schema=False, response_class=HTMLResponse)
    app.add_api_route("/upload", upload, methods=["POST"], include_in_schema=False)
    app.add_api_route("/audits/{job_id}", audit_page, methods=["GET"], include_in_schema=False)
    app.add_api_route("/audits/{job_id}/view", view, methods=["GET"], include_in_schema=False)
    app.add_api_route("/viewer/{name:path}", viewer_file, methods=["GET"], include_in_schema=False)
    app.add_api_route("/login", login_page, methods=["GET"], include_in_schema=False)
    app.add_api_route("/login", login, methods=["POST"], include_in_schema=False)


def _reader(request: Request):
    """The caller if it may read; else a redirect to the login page (the page's 401)."""
    try:
        who = request.app.state.caller(request)
    except HTTPException:
        return None
    return who if "read" in who.scopes else None


def _to_login(request: Request) -> RedirectResponse:
    return RedirectResponse("/login?" + urlencode({"next": request.url.path}), status_code=303)


def index(request: Request, verdict: str = "", status: str = "", platform: str = "", log_sha256: str = "",
          page: int = 1, error: str = ""):  # fmt: skip
    """The audit list and the upload form."""
    who = _reader(request)
    if who is None:
        return _to_login(request)
    store = request.app.state.store
    page = max(int(page), 1)
    filters = {"verdict": verdict, "status": status, "platform": platform, "log_sha256": log_sha256}
    jobs = store.list(**{k: v or None for k, v in filters.items()}, limit=PAGE_SIZE + 1, offset=(page - 1) * PAGE_SIZE)
    active = {k: v for k, v in filters.items() if v}
    return TEMPLATES.TemplateResponse(
        request,
        "index.html",
        {
            "jobs": jobs[:PAGE_SIZE],
            "filters": filters,
            "page": page,
            "prev": "?" + urlencode({**active, "page": page - 1}) if page > 1 else None,
            "next": "?" + urlencode({**active, "page": page + 1}) if len(jobs) > PAGE_SIZE else None,
            "statuses": STATUSES,
            "platforms": ["default"] + [r["name"] for r in store.registered("platform")],
            "cueings": [r["name"] for r in store.registered("cueing")],
            "presets": presets(),
            "perceptions": perception_sets(),
            "counts": store.counts(),
            "error": error,
            "can_write": "write" in who.scopes,
            "who": who.name,
            "version": __version__,
        },
        status_code=400 if error else 200,
    )


async def upload(request: Request):
    """The upload form's target: queue the audit, then its page."""
    caller, accept_upload = request.app.state.caller, request.app.state.accept_upload
    try:
        who = caller(request)
    except HTTPException:
        return _to_login(request)
    if "write" not in who.scopes:
        return index(request, error=f"the key {who.name} may not upload (it has no write scope)")
    try:
        job, _, _ = await accept_upload(request, who)
    except (HTTPException, AuditorError) as e:
        detail = str(e.detail) if isinstance(e, HTTPException) else str(e).splitlines()[0]
        return index(request, error="choose a log file to upload" if "file field `log`" in detail else detail)
    return RedirectResponse(f"/audits/{job.id}", status_code=303)


def audit_page(request: Request, job_id: str):
    """One audit: status, verdict, files, recording and its HTML report."""
    if _reader(request) is None:
        return _to_login(request)
    store, runner = request.app.state.store, request.app.state.runner
    job = store.get(job_id)
    if job is None:
        raise HTTPException(404, f"no audit {job_id}")
    folder = runner.results_dir(job.id)
    report = None
    if job.status == JobStatus.DONE and (folder / REPORTS["json"]).is_file():
        report = json.loads((folder / REPORTS["json"]).read_text())
    return TEMPLATES.TemplateResponse(
        request,
        "audit.html",
        {
            "job": job,
            "report": report,
            "summary": _summary(report) if report else [],
            "files": [REPORTS["markdown"], REPORTS["junit"]] if report else [],
            "drawn": {HTML: (folder / HTML).is_file(), RECORDING: (folder / RECORDING).is_file()},
            "pending": job.status in (JobStatus.QUEUED, JobStatus.RUNNING),
            "version": __version__,
        },
    )


def view(request: Request, job_id: str):
    """Rerun's web viewer opened on the audit's recording."""
    if _reader(request) is None:
        return _to_login(request)
    if request.app.state.store.get(job_id) is None:
        raise HTTPException(404, f"no audit {job_id}")
    rrd = str(request.base_url).rstrip("/") + f"/api/audits/{quote(job_id)}/{RECORDING}"
    return RedirectResponse("/viewer/index.html?" + urlencode({"url": rrd}), status_code=303)


async def viewer_file(request: Request, name: str):
    """A file of Rerun's web viewer, copied from the installed rerun-sdk on first use."""
    from auditor.serve.viewer import FILES, ViewerUnavailable, viewer_assets

    name = name or "index.html"
    if name not in FILES:  # the viewer's own names only
        raise HTTPException(404, f"no viewer file {name}")
    try:
        folder = await asyncio.to_thread(viewer_assets, request.app.state.store.root / "viewer")
    except ViewerUnavailable as e:
        raise HTTPException(503, str(e)) from None
    path = folder / name
    if not path.is_file():
        raise HTTPException(404, f"no viewer file {name}")
    media = {"wasm": "application/wasm", "js": "text/javascript", "html": "text/html"}.get(name.rsplit(".", 1)[-1])
    return FileResponse(path, media_type=media)


def login_page(request: Request, next: str = "/", error: str = ""):
    return TEMPLATES.TemplateResponse(
        request, "login.html", {"next": _local(next), "error": error, "version": __version__},
        status_code=401 if error else 200,
    )  # fmt: skip


async def login(request: Request) -> Response:
    """Keep the given API key in an HttpOnly cookie, if it is one."""
    cookie = request.app.state.cookie
    form = await request.form(max_files=0, max_fields=2)
    secret, target = str(form.get("key") or ""), _local(str(form.get("next") or "/"))
    if request.app.state.config.key_for(secret) is None:
        return login_page(request, target, "that is not a key of this service")
    out = RedirectResponse(target, status_code=303)
    out.set_cookie(cookie, secret, httponly=True, samesite="strict", secure=request.url.scheme == "https")
    return out


def _local(target: str) -> str:
    """Only a path on this service may follow a login (no open redirect)."""
    return target if target.startswith("/") and not target.startswith("//") else "/"


def _summary(report: dict) -> list[str]:
    """The verdict and the suggested scale in the words of ``check``'s summary."""
    from reports.formatting import count_by_limit, scale_sentence, verdict

    counts = count_by_limit(report.get("violations") or [])
    found = ", ".join(f"{n} {name}" for name, n in counts.items())
    lines = [f"{verdict(report)}: " + (f"violations: {found}" if found else "every limit holds")]
    s = scale_sentence(report.get("suggested_scale") or {})
    lines.append(f"Largest safe cue scale: {s.value}: {s.meaning}" + (f" ({s.option})" if s.option else ""))
    fid = report.get("fidelity")
    if fid:
        lines.append(_fidelity_line(fid))
    return lines


def _fidelity_line(fid: dict) -> str:
    """The fidelity at the scale audited (and at the suggested one) in one sentence, from the report's numbers."""
    from reports.fidelity import worst_channel
    from reports.formatting import scale

    def felt(x) -> str:
        return "no cue to feel" if x is None else f"{x:.0f} % of the flight's cues felt"

    at = fid.get("at_suggested")
    text = f"Fidelity: total_thr {fid['total_thr']:.2f}, {felt(fid.get('cues_felt_pct'))} at this scale"
    if at:
        text += f"; {at['total_thr']:.2f}, {felt(at.get('cues_felt_pct'))} at the suggested {scale(at['scale'])}"
    worst = worst_channel(fid)
    return text + (f"; worst channel: {worst}" if worst else "")
