"""``auditor cueing show [C.toml] [--json]``: the resolved cueing parameters."""

import json

from auditor.commands import options
from auditor.status import ExitStatus


def add_parser(subparsers) -> None:
    """Define ``auditor cueing show``."""
    p = subparsers.add_parser(
        "cueing", help="cueing parameters (show)", description="Inspect motion-cueing parameters."
    )
    sub = p.add_subparsers(dest="cueing_command", metavar="ACTION")
    sub.required = True
    show = sub.add_parser(
        "show",
        help="print the resolved cueing parameters",
        description="Print the cueing parameters after defaults and the file are merged, in TOML (default) or JSON.",
    )
    show.add_argument(
        "file", nargs="?", metavar="C.toml", help="cueing file or preset name (default: built-in defaults)"
    )
    show.add_argument("--json", action="store_true", help="print JSON instead of TOML")
    show.add_argument("--scale", type=options.scale, default=1.0, metavar="K", help="show the gains multiplied by K")
    show.set_defaults(run=run)


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, tuple | list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, str):
        return json.dumps(v)
    return repr(v)


def to_toml(data: dict) -> str:
    """Render the nested parameter dict as TOML that load_cueing reads back."""
    lines, tables = [], []
    for key, value in data.items():
        if isinstance(value, dict):
            tables.append((key, value))
        else:
            lines.append(f"{key} = {_toml_value(value)}")
    for name, table in tables:
        lines.append(f"\n[{name}]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def run(args) -> ExitStatus:
    """Print the parameters; errors in the file become ConfigError."""
    import cueing  # lazy: scipy.signal, see auditor.commands

    params = cueing.load_cueing(args.file)
    if args.scale != 1.0:
        params = params.scaled(args.scale)
    data = params.to_dict()
    if args.json:
        print(json.dumps({"schema": "auditor.cueing/1", **data}, indent=2))
    else:
        print(to_toml(data), end="")
    return ExitStatus.PASS
