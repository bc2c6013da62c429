"""The results table: one row per log x platform x cueing, fixed columns.

Column order and dtypes are fixed (:data:`COLUMNS`), whatever executor
produced the rows and whether the table went through Parquet or CSV, so
two runs can be compared with ``DataFrame.equals``. Strings are never
missing ("" where there is nothing to say); numbers are NaN (floats) or
``<NA>`` (nullable ints) on error rows. A force utilisation at a singular
pose is ``inf``.

Writes are atomic (a temporary file in the same folder, then
:func:`os.replace`), so a reader, or a batch interrupted mid-write, never
sees half a table.
"""

from pathlib import Path

import numpy as np

from auditor.audit.result import LIMIT_NAMES
from auditor.core.errors import ConfigError
from auditor.outputs import OutputSet

#: Per limit: worst utilisation, its leg (1..6; <NA> for singularity) and time (s).
LIMIT_COLUMNS = tuple(
    (f"{name}_{what}", dtype)
    for name in LIMIT_NAMES
    for what, dtype in (("utilisation", "float64"), ("leg", "Int64"), ("t", "float64"))
)

#: Every column of the table, in order, with its pandas dtype.
COLUMNS = dict(
    [
        # the scenario
        ("log", "str"),
        ("log_sha256", "str"),
        ("log_bytes", "Int64"),
        ("log_mtime_ns", "Int64"),
        ("platform", "str"),
        ("platform_name", "str"),
        ("cueing", "str"),
        ("cueing_name", "str"),
        ("perception", "str"),  # --perception as given, or "default"
        ("perception_name", "str"),
        ("model", "str"),
        ("scale", "float64"),
        ("suggest", "bool"),
        ("with_optimal", "bool"),  # --with-optimal: the optimal cueing's reference solved too
        ("config_hash", "str"),
        # the outcome
        ("verdict", "str"),  # pass, fail or error
        ("binding_limit", "str"),  # the limit of highest utilisation
        ("worst_utilisation", "float64"),
        ("violated_limits", "str"),  # comma-separated, report order
        ("n_violations", "Int64"),
        # the fidelity (the report's `fidelity`): at the audited scale, then at the suggested one
        ("total_thr", "float64"),  # mean over six channels of rms perceived error / threshold
        ("cues_felt_pct", "float64"),  # % of the vehicle's cue samples the platform cues alike
        ("worst_channel", "str"),  # the channel of largest rms_error_thr
        ("worst_channel_thr", "float64"),
        ("suggested_total_thr", "float64"),
        ("suggested_cues_felt_pct", "float64"),
        ("optimal_total_thr", "float64"),  # the optimal cueing's total_thr (--with-optimal), else NaN
        *LIMIT_COLUMNS,
        ("suggested_scale", "float64"),
        ("suggested_translational", "float64"),
        ("suggested_rotational", "float64"),
        ("samples", "Int64"),
        ("flight_s", "float64"),
        ("n_warnings", "Int64"),
        ("warnings", "str"),  # JSON list of strings
        ("error_type", "str"),  # exception class; "WorkerError" when a worker died
        ("error", "str"),
        ("audit_s", "float64"),  # wall time of the audit itself
        ("auditor_version", "str"),
    ]
)

#: Rows are sorted by these, so a table does not depend on completion order.
SORT_KEYS = ("log", "platform", "cueing")

_STR = [k for k, v in COLUMNS.items() if v == "str"]
_BOOL = [k for k, v in COLUMNS.items() if v == "bool"]


def frame(rows):
    """A DataFrame of rows with :data:`COLUMNS`, sorted by :data:`SORT_KEYS`.

    Parameters
    ----------
    rows : iterable of dict
        Missing keys become NaN / <NA> / "" by dtype; unknown keys are dropped.

    Returns
    -------
    pandas.DataFrame
        One row per row given, :data:`COLUMNS` in order with their dtypes.
    """
    import pandas as pd  # about 1 s: a worker process, which never needs it, does not load it

    df = pd.DataFrame(list(rows), columns=list(COLUMNS))
    return normalise(df)


def normalise(df):
    """Cast to :data:`COLUMNS` dtypes, fill missing strings, sort, reindex."""
    import pandas as pd  # about 1 s: a worker process, which never needs it, does not load it

    df = df.reindex(columns=list(COLUMNS)).copy()
    for k in _STR:
        df[k] = df[k].astype(object).where(df[k].notna(), "").astype(str)
    for k in _BOOL:  # missing (a table of before the column): False
        df[k] = df[k].astype(object).where(df[k].notna(), False)
        df[k] = df[k].map(lambda v: v if isinstance(v, bool | np.bool_) else str(v) == "True")
    df = df.astype({k: v for k, v in COLUMNS.items() if k not in _STR})
    df = df.sort_values(list(SORT_KEYS), kind="stable").reset_index(drop=True)
    return df.astype({k: pd.StringDtype("python", na_value=float("nan")) for k in _STR})


def table_format(path) -> str:
    """ "parquet" or "csv", from the file's extension.

    Raises
    ------
    ConfigError
        Any other extension, or Parquet without pyarrow installed.
    """
    ext = Path(path).suffix.lower()
    if ext == ".csv":
        return "csv"
    if ext in (".parquet", ".pq"):
        try:
            import pyarrow  # noqa: F401  # optional (the batch extra): only asked for by a Parquet table
        except ImportError:
            raise ConfigError(f"{path}: Parquet needs pyarrow (pip install 'auditor[batch]'), or write .csv") from None
        return "parquet"
    got = ext or "no extension"
    raise ConfigError(f"{path}: the results table must be .parquet or .csv, got {got!r}")


def read_table(path):
    """Read a results table written by :func:`write_table`.

    Parameters
    ----------
    path : str or Path
        A .parquet or .csv results table.

    Returns
    -------
    pandas.DataFrame or None
        None when the file does not exist.

    Raises
    ------
    ConfigError
        The file is not a results table (unreadable, or missing key columns).
    """
    import pandas as pd  # about 1 s: a worker process, which never needs it, does not load it

    path = Path(path)
    if not path.exists():
        return None
    fmt = table_format(path)
    try:
        if fmt == "parquet":
            df = pd.read_parquet(path)
        else:
            df = pd.read_csv(
                path,
                dtype={k: str for k in _STR},
                keep_default_na=False,
                na_values={k: [""] for k in COLUMNS if k not in _STR},
            )
    except Exception as e:  # pyarrow and the CSV parser raise many kinds
        why = f"{type(e).__name__}: {e}"
        raise ConfigError(f"{path}: not a readable results table ({why})") from None
    missing = [k for k in ("log", "log_sha256", "config_hash", "verdict") if k not in df.columns]
    if missing:
        cols = ", ".join(missing)
        raise ConfigError(f"{path}: not an auditor batch results table (no column {cols})")
    try:
        return normalise(df)
    except (ValueError, TypeError) as e:
        raise ConfigError(f"{path}: results table with unexpected values ({e})") from None


def write_table(df, path, option: str = "--out") -> None:
    """Write the table atomically, as Parquet or CSV by the file's extension.

    Parameters
    ----------
    df : pandas.DataFrame
        A results table (:func:`frame`).
    path : str or Path
        Where to write it: .parquet or .csv.
    option : str
        The command-line option that named ``path``, for the messages.

    Raises
    ------
    OutputError
        The file cannot be written (a full disk, a folder in its place);
        the message names ``option`` and ``path``. No partial file is left.
    """
    fmt = table_format(path)
    with OutputSet() as out:
        o = out.add(path, option)
        with o.writing() as tmp:
            if fmt == "parquet":
                df.to_parquet(tmp, index=False)
            else:
                df.to_csv(tmp, index=False)
        out.commit()
