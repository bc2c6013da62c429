"""The Stewart platform model of Yomchinda's paper.

- :mod:`~auditor.platform.config`: the platform description (TOML) and the
  embedded Table 1 default;
- :mod:`~auditor.core.demand`: a pose trajectory of P in B;
- :mod:`~auditor.platform.kinematics`: inverse kinematics, Eqs 1-10, and
  forward kinematics (the pose from the six leg lengths);
- :mod:`~auditor.platform.dynamics`: inverse dynamics, Eqs 11-17;
- :mod:`~auditor.platform.sine`: the paper's sinusoid analysis, Eq 18;
- :mod:`~auditor.platform.envelope`: the performance envelope over a frequency grid
  (Eq 18) and the heaviest payload against frequency (Eq 17).

The model takes and returns arrays and frozen dataclasses; it writes no file. Its files are the
edges': the TRAJ and LEGS CSV formats in :mod:`auditor.trajio`, the envelope's JSON and CSV in
:mod:`reports.envelope`, the plots in :mod:`reports.envelope_plot` and :mod:`reports.sine_plot`.
"""

from auditor.core.demand import PlatformDemand, demand_about_point
from auditor.platform._fast import COMPILED_FROM_SAMPLES
from auditor.platform.config import Actuator, Payload, Platform, load_platform
from auditor.platform.dynamics import (
    ActuatorLoads,
    eq17_payload,
    inverse_dynamics,
    payload_capacity,
)
from auditor.platform.kinematics import (
    LegKinematics,
    inverse_kinematics,
    leg_jacobian,
    leg_lengths,
    pose_from_lengths,
)

__all__ = [
    "COMPILED_FROM_SAMPLES",
    "Actuator",
    "ActuatorLoads",
    "LegKinematics",
    "Payload",
    "Platform",
    "PlatformDemand",
    "demand_about_point",
    "eq17_payload",
    "inverse_dynamics",
    "inverse_kinematics",
    "leg_jacobian",
    "leg_lengths",
    "load_platform",
    "payload_capacity",
    "pose_from_lengths",
]
