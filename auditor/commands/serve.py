"""``auditor serve``: the lab's audit service (HTTP API, web page, worker pool; see auditor.serve)."""

import sys
from dataclasses import replace

from auditor.commands.options import bounded
from auditor.core.errors import ConfigError
from auditor.status import ExitStatus

LOCAL = ("127.0.0.1", "localhost", "::1")

#: The numeric options, checked as the line is parsed (one line, exit 2), with the config file's ranges.
PORT = bounded(0, 65535, "a port", integer=True)
WORKERS = bounded(1, 256, "a number of workers", integer=True)
UPLOAD_MB = bounded(0.0, 1 << 20, "a size in MiB", open_low=True)


def add_parser(sub):
    p = sub.add_parser(
        "serve",
        help="run the audit service: upload a log over HTTP or the web page, get a verdict, reports, a recording",
        description=(
            "Serve the audit API (OpenAPI at /docs) and its web page (/). POST /api/audits uploads a log and "
            "queues its audit; GET /api/audits/ID gives the status and the report of `check --json`. Jobs and "
            "results are kept in the data folder (SQLite, and files named by content hash) and survive a "
            "restart; each audit runs in a worker process with a memory and a time limit. --config names a "
            "TOML file with the lab's platforms, cueings, API keys and limits; without API keys the service "
            "listens on this machine only. Needs auditor[serve]."
        ),
    )
    p.add_argument("--data", default="auditor-data", metavar="DIR", help="data folder (default ./auditor-data)")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    p.add_argument("--port", type=PORT, default=8000, help="port, 0 to 65535 (default 8000)")
    p.add_argument("--workers", type=WORKERS, metavar="N",
                   help="audit worker processes, 1 to 256 (default 2, or the config's)")  # fmt: skip
    p.add_argument("--scheduler", metavar="URL", help="run the audits on this Dask scheduler (tcp://host:8786)")
    p.add_argument("--max-upload-mb", type=UPLOAD_MB, metavar="M",
                   help="upload cap, MiB, > 0 to 1048576 (default 512, or the config's)")  # fmt: skip
    p.add_argument("--config", metavar="F", help="the lab's TOML: platforms, cueings, API keys, limits")
    p.add_argument("--new-key", action="store_true",
                   help="print a new API key and the [keys] entry for the config file, then exit")  # fmt: skip
    p.set_defaults(run=run)


def run(args) -> ExitStatus:
    from auditor.serve.config import load_serve_config, new_key

    if args.new_key:
        secret, digest = new_key()
        print(f"API key (give it to its user; it is not stored anywhere): {secret}")
        print(f'config entry:\n[keys.NAME]\nsha256 = "{digest}"\nscopes = ["write"]')
        return ExitStatus.PASS
    config = load_serve_config(args.config)
    overrides = {k: v for k, v in (("workers", args.workers), ("max_upload_mb", args.max_upload_mb)) if v is not None}
    config = replace(config, **overrides)
    if config.workers < 1 or not 0 < config.max_upload_mb <= 1 << 20:
        raise ConfigError("--workers must be at least 1 and --max-upload-mb in (0, 1048576]")
    if args.host not in LOCAL and not config.keys:
        raise ConfigError(
            f"--host {args.host}: without API keys the service listens on this machine only "
            "(give keys in --config; auditor serve --new-key makes one)"
        )
    _check_address(args.host, args.port)  # before the workers start: a port in use is an option's error
    try:
        import uvicorn

        from auditor.serve.app import create_app
    except ImportError as e:
        raise ConfigError(
            f"auditor serve needs its extra: pip install 'auditor[serve]' ({e.name} is missing)"
        ) from None
    app = create_app(args.data, config, scheduler=args.scheduler)
    where = f"Dask at {args.scheduler}" if args.scheduler else f"{config.workers} worker processes"
    access = f"{len(config.keys)} API keys" if config.keys else "no API keys, so on this machine only"
    print(
        f"auditor serve: http://{args.host}:{args.port} (the page at /, API docs at /docs), data in {args.data}, "
        f"{where}; {access}",
        file=sys.stderr,
    )
    try:
        # requests waiting on an audit (?wait=true) must not hold a stop for their whole wait
        uvicorn.run(app, host=args.host, port=args.port, log_level="warning", timeout_graceful_shutdown=5)
    except SystemExit as e:  # uvicorn exits when it cannot start (it has said why, above)
        if e.code not in (0, None):
            raise ConfigError(f"--host {args.host} --port {args.port}: the service could not start") from None
    return ExitStatus.PASS


def _check_address(host: str, port: int) -> None:
    """Refuse, with one line, an address this machine cannot listen on (a port in use, a bad host)."""
    import socket

    if not 0 <= port <= 65535:
        raise ConfigError(f"--port {port}: a port is 0 to 65535")
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
        with socket.socket(infos[0][0], socket.SOCK_STREAM) as s:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as uvicorn binds
            s.bind(infos[0][4])
    except OSError as e:
        raise ConfigError(f"--host {host} --port {port}: cannot listen there ({e.strerror or e})") from None
