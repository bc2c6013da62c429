"""``auditor serve``: the audit service on this machine (being built; see auditor.serve)."""

import sys

from auditor.core.errors import ConfigError
from auditor.status import ExitStatus

LOCAL = ("127.0.0.1", "localhost", "::1")


def add_parser(sub):
    p = sub.add_parser(
        "serve",
        help="run the audit service: upload a log over HTTP, get a verdict and its reports",
        description=(
            "Serve the audit API on HTTP (OpenAPI at /docs): POST /api/audits uploads a log and queues "
            "its audit, GET /api/audits/ID gives the status and the report of `check --json`. Jobs and "
            "results are kept in the data folder (SQLite and files named by content hash) and survive a "
            "restart. Not built yet: API keys, registered platforms, per-job limits, Dask, the web page; "
            "without API keys the service listens on this machine only. Needs auditor[serve]."
        ),
    )
    p.add_argument("--data", default="auditor-data", metavar="DIR", help="data folder (default ./auditor-data)")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1; local only)")
    p.add_argument("--port", type=int, default=8000, help="port (default 8000)")
    p.add_argument("--workers", type=int, default=2, metavar="N", help="audit worker processes (default 2)")
    p.add_argument("--max-upload-mb", type=float, default=512.0, metavar="M", help="upload cap, MiB (default 512)")
    p.set_defaults(run=run)


def run(args) -> ExitStatus:
    if args.host not in LOCAL:
        raise ConfigError(
            f"--host {args.host}: without API keys (not built yet) the service listens on this machine only"
        )
    if args.workers < 1 or not 0 < args.max_upload_mb <= 1 << 20:
        raise ConfigError("--workers must be at least 1 and --max-upload-mb in (0, 1048576]")
    try:
        import uvicorn

        from auditor.serve.app import create_app
    except ImportError as e:
        raise ConfigError(
            f"auditor serve needs its extra: pip install 'auditor[serve]' ({e.name} is missing)"
        ) from None
    app = create_app(args.data, workers=args.workers, max_upload_mb=args.max_upload_mb)
    print(
        f"auditor serve: http://{args.host}:{args.port} (API docs at /docs), data in {args.data}; "
        "no API keys, so on this machine only",
        file=sys.stderr,
    )
    uvicorn.run(app, host=args.host, port=args.port, log_level="warning")
    return ExitStatus.PASS
