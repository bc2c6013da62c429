"""Perceived motion: what the pilot's vestibular system would feel.

The layer beside :mod:`cueing` (docs/perception.md): the vehicle's motion
and the platform's motion go through the same vestibular model (the
semicircular canals on each angular rate, the otoliths on each
specific-force axis), and the fidelity metrics compare the two perceived
signals against the perception thresholds. Parameter sets are data
(``perception/sets/*.toml``), each value with its publication and where it
was read.

Public API
----------
load_perception(name_or_path=None) -> PerceptionParams
perception_sets() -> list of set names
vehicle_channels(omega_body, f_body, offset_body_m, *, fs_hz, segments) -> (n, 6)
platform_channels(rpy, rpy_rate, rpy_acc, a_base, head_platform_m) -> (n, 6)
perceive(t_s, x, models, segments) -> perceived signals
score(t_s, vehicle, platform, params, segments) -> Scored
fidelity(perceived_vehicle, perceived_platform, thresholds, rest) -> Fidelity

Frames and units as in docs/model.md: x forward, y right, z down; rates in
rad/s, specific force in m/s^2 (at rest (0, 0, -9.80665)).
"""

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from perception.filtering import perceive
from perception.inputs import G, platform_channels, vehicle_channels
from perception.metrics import ChannelFidelity, Fidelity, fidelity
from perception.models import CHANNELS, channel_models
from perception.params import DEFAULT_SET, PerceptionParams, load_perception, params_from_dict, perception_sets

__all__ = [
    "CHANNELS",
    "DEFAULT_SET",
    "ChannelFidelity",
    "Fidelity",
    "PerceptionParams",
    "Scored",
    "channel_models",
    "fidelity",
    "load_perception",
    "params_from_dict",
    "perceive",
    "perception_sets",
    "platform_channels",
    "rest_perceived",
    "score",
    "vehicle_channels",
]


@dataclass(frozen=True)
class Scored:
    """Both motions as perceived, and the fidelity of the one to the other.

    Attributes
    ----------
    vehicle, platform : ndarray, shape (n, 6)
        Perceived signals on the series' samples, :data:`CHANNELS` order
        (rad/s, m/s^2).
    fidelity : Fidelity
        The platform's perceived motion scored against the vehicle's.
    """

    vehicle: NDArray
    platform: NDArray
    fidelity: Fidelity


def rest_perceived(params: PerceptionParams) -> NDArray:
    """What the model perceives at rest, level (six channels): zero but on fz,
    the otolith's DC gain times the rest specific force -9.80665 m/s^2.

    Parameters
    ----------
    params : PerceptionParams
        The set whose models perceive.

    Returns
    -------
    ndarray, shape (6,)
        :data:`CHANNELS` order: rad/s for the rates, m/s^2 for fx, fy, fz.
    """
    rest_input = np.array([0.0, 0.0, 0.0, 0.0, 0.0, -G])
    return np.array([m.dc_gain() for m in channel_models(params)]) * rest_input


def score(
    t_s: ArrayLike,
    vehicle: ArrayLike,
    platform: ArrayLike,
    params: PerceptionParams,
    segments: Sequence[tuple[int, int]] = (),
) -> Scored:
    """Perceive both motions and score the platform's against the vehicle's.

    Parameters
    ----------
    t_s : array_like, shape (n,)
        The series' time, s, uniform within each segment.
    vehicle, platform : array_like, shape (n, 6)
        From :func:`vehicle_channels` and :func:`platform_channels`, on the
        series' clock.
    params : PerceptionParams
        From :func:`load_perception`.
    segments : sequence of (int, int), optional
        Half-open ranges between gaps; each restarts the filters.

    Returns
    -------
    Scored
        Both perceived signals (n, 6) and the fidelity of the platform's to
        the vehicle's.
    """
    both = np.stack([np.asarray(vehicle, dtype=float), np.asarray(platform, dtype=float)], axis=2)
    out = perceive(t_s, both, channel_models(params), segments)
    v, p = out[:, :, 0], out[:, :, 1]
    return Scored(v, p, fidelity(v, p, params.thresholds.si, rest_perceived(params)))
