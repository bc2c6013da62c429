"""``auditor submit LOG --server URL``: audit a log on the lab's service, as ``check`` would here."""

import os
import sys
from pathlib import Path

from auditor.commands import options
from auditor.core.errors import AuditorError, ConfigError
from auditor.core.models import MODELS
from auditor.status import ExitStatus


def add_parser(sub):
    p = sub.add_parser(
        "submit",
        help="audit a log on an `auditor serve` service; with --wait, its summary and exit code are check's",
        description=(
            "Upload LOG to the audit service at URL. With --wait, wait for the verdict, print the summary "
            "`check` prints and exit as `check` does (0 pass, 1 fail, 2 a log or option the service "
            "refuses or cannot be reached, 3 an internal error); without, print the job's id and links. "
            "--platform and --cueing take a name the service has registered (or a cueing preset), or a "
            "TOML file here, which is uploaded with the log; so does --perception (a perception set's name, "
            "or a TOML file to upload). A service with API keys reads the key from "
            "the environment variable AUDITOR_API_KEY or from --key-file."
        ),
    )
    p.add_argument("log", metavar="LOG", help="flight log to upload")
    p.add_argument("--server", required=True, metavar="URL", help="the service, e.g. http://127.0.0.1:8000")
    p.add_argument("--wait", action="store_true", help="wait for the verdict (exit code as check's)")
    p.add_argument("--platform", metavar="NAME|FILE", help="a registered platform, or a platform TOML to upload")
    p.add_argument("--cueing", metavar="NAME|FILE", help="a registered cueing or preset, or a cueing TOML to upload")
    p.add_argument(
        "--perception",
        metavar="NAME|FILE",
        help="a perception set's name, or a perception TOML to upload (default: bruschetta-benson)",
    )
    p.add_argument("--scale", type=options.scale, default=1.0, metavar="K", help=options.SCALE_HELP)
    p.add_argument("--model", choices=MODELS, default="paper")
    p.add_argument("--no-suggest", action="store_true", help="skip the suggested-scale search")
    p.add_argument(
        "--with-optimal", action="store_true", help="also solve the optimal cueing's reference (fidelity.optimal)"
    )
    p.add_argument("--key-file", metavar="F", help="file holding the API key (default: $AUDITOR_API_KEY)")
    p.add_argument("--timeout", type=options.bounded(0.0, 86400.0, "a time in s", open_low=True), default=600.0,
                   metavar="S", help="seconds to wait in all, up to 86400 (default 600)")  # fmt: skip
    p.set_defaults(run=run)


def run(args) -> ExitStatus:
    try:
        import httpx
    except ImportError:
        raise ConfigError("auditor submit needs httpx: pip install 'auditor[serve]'") from None
    import reports

    path = Path(args.log)
    if not path.is_file():
        raise FileNotFoundError(2, "no such file", str(path))
    form = {"scale": repr(args.scale), "model": args.model, "suggest": str(not args.no_suggest).lower(),
            "with_optimal": str(args.with_optimal).lower()}  # fmt: skip
    files: dict = {}
    for field in ("platform", "cueing", "perception"):
        value = getattr(args, field)
        if value and Path(value).is_file():  # a file here is uploaded; anything else is a name on the service
            files[field] = (Path(value).name, Path(value).read_bytes())
        elif value:
            form[field] = value
    url = args.server.rstrip("/")
    headers = _auth(args.key_file)
    try:
        with open(path, "rb") as fh:  # streamed, not read into memory
            r = httpx.post(f"{url}/api/audits", params={"wait": "true" if args.wait else "false"},
                           files={"log": (path.name, fh), **files}, data=form, headers=headers,
                           timeout=args.timeout)  # fmt: skip
        job = _job(r, url)
        if args.wait:
            job = _until_done(httpx, url, job, args.timeout, headers)
    except httpx.HTTPError as e:
        raise AuditorError(f"--server {url}: cannot reach the service ({type(e).__name__}: {e})") from None
    page = f"{url}{job['links']['page']}"
    if not args.wait:
        print(f"{job['id']}: {job['status']}; {page}")
        return ExitStatus.PASS
    if job["status"] == "error":
        raise (AuditorError if job.get("exit_code") == 2 else RuntimeError)(job.get("error") or "the audit failed")
    text = reports.to_text(job["report"])
    print(text)
    for w in job["report"].get("warnings", []):
        print(f"auditor: warning: {w}", file=sys.stderr)
    print(f"auditor: the audit on the service: {page}", file=sys.stderr)
    return ExitStatus(job["exit_code"])


def _auth(key_file: str | None) -> dict:
    """The Authorization header from --key-file or $AUDITOR_API_KEY (never from the command line,
    where other users of the machine could read it); none without either."""
    if key_file:
        try:
            secret = Path(key_file).read_text(encoding="utf-8").strip()
        except (OSError, UnicodeDecodeError) as e:
            raise ConfigError(f"--key-file {key_file}: {getattr(e, 'strerror', None) or e}") from None
    else:
        secret = os.environ.get("AUDITOR_API_KEY", "").strip()
    return {"Authorization": f"Bearer {secret}"} if secret else {}


def _job(r, url: str) -> dict:
    """The job of a response, or the one-line error the service gave."""
    try:
        body = r.json()
    except ValueError:
        body = {}
    if r.status_code in (200, 202) or (r.status_code == 400 and "status" in body):
        return body
    detail = body.get("detail") if isinstance(body, dict) else None
    raise AuditorError(f"--server {url}: {r.status_code} {detail or r.reason_phrase}")


def _until_done(httpx, url: str, job: dict, timeout: float, headers: dict) -> dict:
    import time

    end = time.monotonic() + timeout
    while job["status"] not in ("done", "error"):
        if time.monotonic() > end:
            raise AuditorError(f"--server {url}: audit {job['id']} not done after {timeout:g} s ({job['status']})")
        time.sleep(0.5)
        job = _job(httpx.get(f"{url}/api/audits/{job['id']}", headers=headers, timeout=30), url)
    return job
