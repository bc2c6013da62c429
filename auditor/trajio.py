"""The TRAJ (platform demand) and LEGS (leg results) CSV formats.

TRAJ, the input of ``auditor demand`` (README): ``t,x,y,z,roll,pitch,yaw`` (pose of P in B:
s, m, rad) and optionally ``vx,vy,vz,ax,ay,az`` (m/s, m/s^2) and
``roll_rate,pitch_rate,yaw_rate,roll_acc,pitch_acc,yaw_acc`` (Euler-angle
rates, rad/s and rad/s^2). A missing group of derivative columns is
computed by second-order differences of the one above it, with a warning.

LEGS: ``t, L1..L6, Ldot1..Ldot6, F1..F6`` (m, m/s, N; F positive pushes the
platform away from the base) and ``cond`` (Eq 15's condition number).

These are the files of ``auditor cue`` and ``auditor demand``, so they sit at the edge, beside
:mod:`auditor.outputs`, not in the model: the model takes and returns arrays
(:class:`~auditor.core.demand.PlatformDemand`, ``ActuatorLoads``) and reads or writes no file.
This module uses core and the model's types only, and nothing below the commands imports it.
"""

from typing import TYPE_CHECKING

import numpy as np
import pandas as pd  # at the top: only `cue` and `demand` import this module, and they do so lazily

from auditor.core.demand import PlatformDemand
from auditor.core.errors import LogFormatError

if TYPE_CHECKING:
    from auditor.platform.dynamics import ActuatorLoads

POSE = ["x", "y", "z", "roll", "pitch", "yaw"]
VEL = ["vx", "vy", "vz", "roll_rate", "pitch_rate", "yaw_rate"]
ACC = ["ax", "ay", "az", "roll_acc", "pitch_acc", "yaw_acc"]
TRAJ_COLUMNS = ["t", *POSE, *VEL[:3], *ACC[:3], *VEL[3:], *ACC[3:]]


def write_demand_csv(path, demand: PlatformDemand) -> None:
    """Write a demand as TRAJ CSV with every derivative column."""
    cols = {
        "t": demand.t_s,
        **dict(zip(POSE, np.hstack([demand.p_base, demand.rpy]).T)),
        **dict(zip(VEL[:3], demand.v_base.T)),
        **dict(zip(ACC[:3], demand.a_base.T)),
        **dict(zip(VEL[3:], demand.rpy_rate.T)),
        **dict(zip(ACC[3:], demand.rpy_acc.T)),
    }
    pd.DataFrame(cols)[TRAJ_COLUMNS].to_csv(path, index=False, float_format="%.9g")


def read_demand_csv(path) -> tuple[PlatformDemand, list[str]]:
    """Read TRAJ CSV.

    Returns
    -------
    demand : PlatformDemand
    warnings : list of str
        Says which derivatives were computed by differences.

    Raises
    ------
    LogFormatError
        For a file that is not CSV, lacks columns, holds non-numbers or
        non-finite values, or whose times do not increase.
    """
    df = _read_numeric_csv(path, ["t", *POSE], "TRAJ")
    t = df["t"].to_numpy()
    if len(t) < 2:
        raise LogFormatError(f"{path}: TRAJ needs at least 2 samples, got {len(t)}")
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        raise LogFormatError(f"{path}: time `t` does not increase at row {bad[0] + 3} ({t[bad[0]]} -> {t[bad[0] + 1]})")
    warnings: list[str] = []
    pose = df[POSE].to_numpy()
    for part in (VEL[:3], VEL[3:], ACC[:3], ACC[3:]):
        present = [c for c in part if c in df.columns]
        if present and len(present) < 3:
            raise LogFormatError(f"{path}: TRAJ has {', '.join(present)} but not all of {', '.join(part)}")
    vel = _group(df, VEL, pose, t, "velocity", warnings)
    acc = _group(df, ACC, vel, t, "acceleration", warnings)
    demand = PlatformDemand(t, pose[:, :3], pose[:, 3:], vel[:, :3], vel[:, 3:], acc[:, :3], acc[:, 3:])
    return demand, [f"{path}: {w}" for w in warnings]


def _group(df, cols, below, t, what, warnings):
    out = np.empty((len(t), 6))
    for half in (slice(0, 3), slice(3, 6)):
        names = cols[half]
        if all(c in df.columns for c in names):
            out[:, half] = df[names].to_numpy()
        else:
            out[:, half] = np.gradient(below[:, half], t, axis=0, edge_order=2)
            warnings.append(f"no columns {','.join(names)}: {what} computed by differences")
    return out


def _read_numeric_csv(path, required, kind) -> pd.DataFrame:
    try:
        df = pd.read_csv(path, skipinitialspace=True)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as e:
        raise LogFormatError(f"{path}: not a {kind} CSV file ({str(e).splitlines()[0]})") from None
    df.columns = [str(c).strip() for c in df.columns]
    missing = [c for c in required if c not in df.columns]
    if missing:
        raise LogFormatError(f"{path}: {kind} CSV lacks column(s) {', '.join(missing)}")
    for c in df.columns:
        if not pd.api.types.is_numeric_dtype(df[c]):
            raise LogFormatError(f"{path}: column `{c}` holds values that are not numbers")
    values = df.to_numpy(dtype=float)
    if not np.all(np.isfinite(values)):
        row, col = np.argwhere(~np.isfinite(values))[0]
        raise LogFormatError(f"{path}: row {row + 2}, column `{df.columns[col]}` is empty or not finite")
    return df.astype(float)


def write_legs_csv(path, t_s, loads: "ActuatorLoads") -> None:
    """Write LEGS CSV: t, L1..L6, Ldot1..Ldot6, F1..F6, cond.

    Parameters
    ----------
    path : str or path-like
    t_s : ndarray, shape (n,)
        Time, s.
    loads : ActuatorLoads
        Of the same n samples: leg length (m) and speed (m/s), actuator force (N), and Eq 15's
        condition number when it was computed (else no ``cond`` column).
    """
    kin = loads.kinematics
    cols = {"t": t_s}
    for prefix, arr in (("L", kin.length), ("Ldot", kin.speed), ("F", loads.force)):
        cols.update({f"{prefix}{i + 1}": arr[:, i] for i in range(6)})
    if loads.condition is not None:
        cols["cond"] = loads.condition
    pd.DataFrame(cols).to_csv(path, index=False, float_format="%.9g")
