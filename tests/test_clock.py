"""``FlightSeries.clock`` is a frozen, validated :class:`Clock`; the series' maps are read-only (issue 29, item 3).

The reference for the readers' clocks is ``tests/clock_legacy.json``: ``json.dumps`` of the mutable
``clock`` dict every reader returned before the ``Clock`` type (commit ee8dbfc), for the logs built
below, written then by that code. ``Clock.to_dict()`` must give the same text, byte for byte (same keys,
same order, same values): it is the ``clock`` of ``inspect --json``, and the report's ``boots`` and
gap causes are its parts. Change that file only with a deliberate change of what the readers find.
"""

import copy
import dataclasses
import json
import pickle
from pathlib import Path
from types import MappingProxyType

import _hostile as H
import numpy as np
import pytest

from auditor.core.errors import ShapeError
from auditor.core.series import Boot, BootEvidence, Clock, FlightSeries, Gap, GapCause, QuantityGap
from auditor.logs import inspect_log, read_flight
from samples.make_hostile import Scenario, bin_bytes, tlog_records, write_tlog

LEGACY = json.loads((Path(__file__).parent / "clock_legacy.json").read_text())


def _bytes(path: Path, data: bytes) -> Path:
    path.write_bytes(data)
    return path


#: name -> a builder of the log (in a folder), the logs of ``clock_legacy.json``
LOGS = {
    "tlog-sample": lambda d: H.SAMPLE,
    "tlog-hostile": lambda d: write_tlog(d / "hostile.tlog", tlog_records(Scenario())),
    "bin-hostile": lambda d: _bytes(d / "hostile.bin", bin_bytes(Scenario())),
    "bin-corpus": lambda d: H.bin_corpus().write(d / "c.bin"),
    "ulg-corpus": lambda d: H.ulg_corpus().write(d / "c.ulg"),
    "csv-uniform": lambda d: H.csv_corpus().write(d / "c.csv"),  # on a uniform base: no clock cleaning
    "csv-gap": lambda d: _bytes(
        d / "gap.csv", H.csv_text(np.concatenate([np.arange(0, 5, 0.02), np.arange(8, 12, 0.02)]))
    ),
    "tlog-unix-imu": lambda d: write_tlog(
        d / "u.tlog",
        tlog_records(Scenario(receive_rate=1.05, imu_unix=True, latency={"ATTITUDE": 0.01, "RAW_IMU": 0.01})),
    ),
    "ulg-flipped-1": lambda d: _bytes(d / "f.ulg", H.flipped(H.ulg_corpus().data(), 0.0005, seed=1)),  # implausible
    "tlog-flipped-2": lambda d: _bytes(d / "f.tlog", H.flipped(H.tlog_corpus().data(), 0.001, seed=2)),  # 2 resets
}


def test_the_legacy_file_covers_every_log():
    assert list(LEGACY) == list(LOGS)


@pytest.mark.parametrize("name", LOGS)
def test_to_dict_is_the_dict_the_readers_gave_before(tmp_path, name):
    """Byte for byte as ``json.dumps`` wrote the old dict, and ``inspect --json``'s ``clock`` too."""
    p = LOGS[name](tmp_path)
    clock = read_flight(p).clock
    assert isinstance(clock, Clock)
    assert json.dumps(clock.to_dict()) == json.dumps(LEGACY[name])
    assert json.dumps(inspect_log(p).to_dict()["clock"]) == json.dumps(LEGACY[name])


def test_the_legacy_logs_hold_what_the_comparison_needs():
    """The comparison can fail where it matters: the logs include a reboot (boots, gap causes), two
    resets, dropped implausible samples, and a CSV whose clock leaves out wraps, boots and causes."""
    assert LEGACY["tlog-hostile"]["resets"] == 1 and LEGACY["tlog-hostile"]["gap_causes"][0]["cause"] == "reboot"
    assert LEGACY["tlog-flipped-2"]["resets"] == 2
    assert sum(LEGACY["ulg-flipped-1"]["implausible"].values()) > 0
    assert not {"wraps", "boots", "gap_causes"} & set(LEGACY["csv-uniform"])


def test_attributes_are_the_dict_s_values(tmp_path):
    """The typed fields read what the dict held: counts, gaps as named tuples, boots and causes."""
    s = read_flight(LOGS["tlog-hostile"](tmp_path))
    c, d = s.clock, LEGACY["tlog-hostile"]
    assert (c.field, c.t0_s, c.resets, c.stale, c.outliers, c.gaps) == (
        d["field"], d["t0_s"], d["resets"], d["stale"], d["outliers"], d["gaps"]
    )  # fmt: skip
    ((t, length),) = c.gap_list
    assert c.gap_list[0] == Gap(t_start_s=t, length_s=length) and [t, length] == d["gap_list"][0]
    assert all(isinstance(g, QuantityGap) and g.bridged is False for g in c.quantity_gaps)
    assert c.gap_causes == (GapCause("reboot", ("attitude", "rates", "specific_force")),)
    b2 = c.boots[1]
    assert b2.placed_by == "receive clock" and b2.evidence.lag_jump_s == d["boots"][1]["evidence"]["lag_jump_s"]
    assert b2.evidence.signs == tuple(d["boots"][1]["evidence"]["signs"])


# --------------------------------------------------------------------------- validation


def _ok(**over) -> dict:
    """Keyword arguments of a valid clock with one reboot and one gap between segments, ``over`` applied."""
    kw = dict(
        field="ATTITUDE.time_boot_ms", t0_s=35.0, resets=1, steps_back=0, duplicates=0, stale=3, outliers=1,
        wraps=0, gaps=1, gap_list=[(10.96, 3.04)], gap_causes=[GapCause("reboot", ["attitude"])],
        quantity_gaps=[("attitude", 10.976, 3.02, False)], boot_offsets_s=[0.0, 47.0],
        boots=[Boot(1, 0.0, 10.96), Boot(2, 14.0, 25.96, "receive clock", BootEvidence(["lag jump"], -43.98, 47.0))],
        implausible={"attitude": 0, "rates": 0, "specific_force": 0},
    )  # fmt: skip
    return {**kw, **over}


def test_a_valid_clock_is_made_of_tuples_and_a_read_only_map():
    c = Clock(**_ok())
    assert isinstance(c.gap_list, tuple) and isinstance(c.boot_offsets_s, tuple) and isinstance(c.boots, tuple)
    assert c.boots[1].evidence.signs == ("lag jump",) and c.gap_causes[0].quantities == ("attitude",)
    assert isinstance(c.implausible, MappingProxyType)
    assert Clock().to_dict()["boot_offsets_s"] == [0.0]  # a series made in code: one boot, no offset


BAD = {
    "a negative count": (dict(resets=-1), "`clock.resets`"),
    "a float count": (dict(stale=1.5), "`clock.stale`"),
    "a bool count": (dict(outliers=True), "`clock.outliers`"),
    "a negative wrap count": (dict(wraps=-2), "`clock.wraps`"),
    "a string for t0": (dict(t0_s="35"), "`clock.t0_s`"),
    "a NaN t0": (dict(t0_s=float("nan")), "`clock.t0_s`"),
    "a field that is no string": (dict(field=3), "`clock.field`"),
    "a gap of one value": (dict(gap_list=[(10.96,)]), "`clock.gap_list[0]`"),
    "a gap of negative length": (dict(gap_list=[(10.96, -3.0)]), "`clock.gap_list[0].length_s`"),
    "a gap list that is a dict": (dict(gap_list={}), "`clock.gap_list`"),
    "bridged as a string": (dict(quantity_gaps=[("attitude", 1.0, 1.0, "no")]), "`clock.quantity_gaps[0].bridged`"),
    "a boot as a dict": (dict(boots=[{"boot": 1}, {"boot": 2}]), "`clock.boots[0]`"),
    "a cause as a dict": (dict(gap_causes=[{"cause": "reboot"}]), "`clock.gap_causes[0]`"),
    "an infinite offset": (dict(boot_offsets_s=[0.0, float("inf")]), "`clock.boot_offsets_s[1]`"),
    "a negative implausible count": (dict(implausible={"attitude": -1}), "`clock.implausible['attitude']`"),
    "an implausible list": (dict(implausible=[0, 0, 0]), "`clock.implausible`"),
    "gaps not the quantity gaps": (dict(gaps=2), "`clock.gaps`"),
    "offsets not resets + 1": (dict(boot_offsets_s=[0.0]), "`clock.boot_offsets_s`"),
    "boots not resets + 1": (dict(boots=[Boot(1)]), "`clock.boots`"),
    "boots out of order": (dict(boots=[Boot(2), Boot(1)]), "`clock.boots`"),
    "a cause per gap missing": (dict(gap_causes=[]), "`clock.gap_causes`"),
}


@pytest.mark.parametrize("over, named", BAD.values(), ids=BAD.keys())
def test_a_bad_field_is_refused_naming_it(over, named):
    Clock(**_ok())  # the base is valid: the one change is refused
    with pytest.raises(ShapeError, match="expected") as e:
        Clock(**_ok(**over))
    assert named in str(e.value) and "\n" not in str(e.value)


@pytest.mark.parametrize(
    "make, named",
    [
        (lambda: Boot(0), "`boot.boot`"),
        (lambda: Boot(1, t_start_s="0"), "`boot.t_start_s`"),
        (lambda: Boot(2, placed_by="guessed"), "`boot.placed_by`"),
        (lambda: Boot(2, evidence={"signs": []}), "`boot.evidence`"),
        (lambda: BootEvidence(["lag jmup"]), "`evidence.signs[0]`"),
        (lambda: BootEvidence("step back"), "`evidence.signs`"),  # a string is not a list of signs
        (lambda: BootEvidence([], step_s=float("nan")), "`evidence.step_s`"),
        (lambda: GapCause("lost"), "`gap_cause.cause`"),
        (lambda: GapCause("reboot", [1]), "`gap_cause.quantities[0]`"),
    ],
)
def test_the_parts_of_a_clock_check_themselves(make, named):
    with pytest.raises(ShapeError, match="expected") as e:
        make()
    assert named in str(e.value)


def _series(**over) -> FlightSeries:
    n = 5
    kw = dict(t_s=np.arange(n) / 50.0, rpy=np.zeros((n, 3)), omega_body=np.zeros((n, 3)), f_body=np.zeros((n, 3)))
    return FlightSeries(**{**kw, **over})


@pytest.mark.parametrize(
    "over, named",
    [
        (dict(clock={"resets": 0}), "`clock`"),  # the old dict is no clock
        (dict(sources={"attitude": 30}), "`sources['attitude']`"),
        (dict(sources=[("attitude", "ATTITUDE")]), "`sources`"),
        (dict(native_rate_hz={"attitude": -1.0}), "`native_rate_hz['attitude']`"),
        (dict(native_rate_hz={"attitude": "50"}), "`native_rate_hz['attitude']`"),
        (dict(native_rate_hz={1: 50.0}), "`native_rate_hz key`"),
    ],
)
def test_the_series_refuses_a_clock_that_is_not_one_and_bad_maps(over, named):
    with pytest.raises(ShapeError, match="expected") as e:
        _series(**over)
    assert named in str(e.value)


# --------------------------------------------------------------------------- frozen


def test_a_reader_s_clock_and_maps_cannot_be_changed(tmp_path):
    """What the readers found is what every stage sees: nothing downstream can edit it in place."""
    s = read_flight(LOGS["ulg-flipped-1"](tmp_path))
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.clock.resets = 2  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.clock.boots[0].placed_by = "receive clock"  # type: ignore[misc]
    with pytest.raises(TypeError):
        s.clock.implausible["attitude"] = 0  # type: ignore[index]
    with pytest.raises(TypeError):
        s.sources["attitude"] = "made up"  # type: ignore[index]
    with pytest.raises(TypeError):
        s.native_rate_hz["attitude"] = 1.0  # type: ignore[index]
    with pytest.raises(AttributeError):
        s.clock.boots.append(s.clock.boots[0])  # type: ignore[union-attr]


def test_the_maps_are_copies_of_what_was_passed():
    """A caller's dict edited after the series is made does not change the series."""
    rates = {"attitude": 50.0}
    s = _series(native_rate_hz=rates, sources={"attitude": "A"})
    rates["attitude"] = 1.0
    assert s.native_rate_hz == {"attitude": 50.0}
    assert dataclasses.replace(s, name="again").sources == {"attitude": "A"}  # replace re-validates the proxies


def test_a_changed_clock_is_a_new_one_checked_again():
    c = Clock(**_ok())
    assert dataclasses.replace(c, stale=4).stale == 4 and c.stale == 3
    with pytest.raises(ShapeError, match="`clock.stale`"):
        dataclasses.replace(c, stale=-4)


# --------------------------------------------------------------------------- pickling


def test_pickled_the_series_keeps_its_arrays_and_maps_read_only(tmp_path):
    """As a batch worker receives it. Numpy alone unpickles a writeable array (checked first, so the
    test can fail), and a MappingProxyType does not pickle at all: the series' own hooks do both."""
    assert pickle.loads(pickle.dumps(np.zeros(3))).flags.writeable
    with pytest.raises(TypeError):
        pickle.dumps(MappingProxyType({}))
    s = read_flight(LOGS["tlog-hostile"](tmp_path))
    for back in (pickle.loads(pickle.dumps(s)), copy.deepcopy(s), copy.copy(s)):
        for name in ("t_s", "rpy", "omega_body", "f_body"):
            a = getattr(back, name)
            assert a.flags.writeable is False, name
            np.testing.assert_array_equal(a, getattr(s, name))
        for name in ("sources", "native_rate_hz"):
            assert isinstance(getattr(back, name), MappingProxyType) and getattr(back, name) == getattr(s, name)
        assert back.clock == s.clock and isinstance(back.clock.implausible, MappingProxyType)
        assert json.dumps(back.clock.to_dict()) == json.dumps(LEGACY["tlog-hostile"])
        assert back.segments == s.segments and back.warnings == s.warnings and back.faithful == s.faithful
        with pytest.raises(TypeError):
            back.sources["attitude"] = "made up"  # type: ignore[index]
