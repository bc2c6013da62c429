"""The washout's filter design and filtering without scipy.signal, against scipy.signal.

References: ``scipy.signal``'s ``tf2zpk``/``bilinear_zpk``/``zpk2sos``/
``sosfilt_zi`` for :mod:`auditor.core.filter_design`, and ``scipy.signal.sosfilt``
for ``auditor.core.sosfilter.sosfilt`` (scipy's own loop, loaded alone); both are held to them bit for bit. Last,
``auditor check`` of the sample flight must import neither scipy.signal nor numba.
"""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from auditor.core import filter_design as design
from auditor.core import sosfilter as _fast
from cueing import filters, load_cueing, presets
from cueing.classical import replay_filter, rotational_filter, translational_filters

ROOT = Path(__file__).resolve().parents[1]
RATES = (10.0, 25.0, 50.0, 100.0, 200.0, 400.0, 1000.0)


def preset_filters():
    """Every filter the washout designs, for the defaults and each preset."""
    out = []
    for name in [None, *presets()]:
        p = load_cueing(name)
        for i in range(3):
            out += list(translational_filters(p, i))
            for hp in (rotational_filter(p, i), replay_filter(p, i)):
                out += [hp, hp.integrated(1)] if hp.a != (1.0,) else [hp]
        out.append(filters.lowpass2(p.tilt.lp_cutoff_hz, p.tilt.lp_damping))
    return out


def random_filters(seed, count=8):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        f, d, fb = 10 ** rng.uniform(-3, 1), rng.uniform(0.05, 3.0), 10 ** rng.uniform(-3, 0)
        hp3 = filters.highpass3(f, d, fb)
        out += [filters.highpass1(f), filters.highpass2(f, d), filters.lowpass2(f, d), hp3]
        out += [hp3.integrated(1), hp3.integrated(2), hp3.times(filters.lowpass2(2 * f, d))]
    return out


def scipy_design(tf, fs):
    z, p, k = signal.tf2zpk(tf.b, tf.a)
    return signal.zpk2sos(*signal.bilinear_zpk(z, p, k, fs))


def numpy_design(tf, fs):
    z, p, k = design.tf2zpk(tf.b, tf.a)
    return design.zpk2sos(*design.bilinear_zpk(z, p, k, fs))


@pytest.mark.parametrize("which", ["presets", "random0", "random1"])
def test_design_is_scipys_bit_for_bit(which):
    tfs = preset_filters() if which == "presets" else random_filters(int(which[-1]))
    for tf in [filters.identity(), *tfs]:
        for fs in RATES:
            ref = scipy_design(tf, fs)
            got = numpy_design(tf, fs)
            assert got.shape == ref.shape and np.array_equal(got, ref), (tf.name, fs)
            assert np.array_equal(design.sosfilt_zi(ref), signal.sosfilt_zi(ref)), (tf.name, fs)
            assert np.array_equal(tf.sos(fs), ref)


def test_design_of_odd_orders_and_real_poles():
    """Overdamped (real pole pairs), first- and third-order: the pairing's other branches."""
    for tf in (
        filters.highpass2(0.3, 2.5),
        filters.lowpass2(0.3, 1.0),  # a double real pole
        filters.highpass3(0.3, 2.5, 0.1),
        filters.highpass1(0.2).times(filters.highpass1(0.5)).times(filters.highpass1(0.9)),
        filters.ContinuousFilter((1.0, 2.0, 3.0), (1.0, 4.0, 6.0, 4.0, 1.0)),
    ):
        for fs in RATES:
            assert np.array_equal(numpy_design(tf, fs), scipy_design(tf, fs)), (tf, fs)


def _sos_cases():
    rng = np.random.default_rng(3)
    out = [signal.butter(n, 0.1, output="sos") for n in (1, 2, 3, 6)]
    out.append(signal.cheby1(4, 1.0, [0.1, 0.3], btype="band", output="sos"))
    out.append(filters.highpass3(0.16, 0.7, 0.05).integrated(2).sos(50.0))
    out.append(np.array([[rng.normal(), rng.normal(), rng.normal(), 1.0, -0.5, 0.06]]))
    return out


@pytest.fixture(params=["scipy's loop", "numba kernel"])
def path(request, monkeypatch):
    """Each of sosfilt's two paths, whatever this process has loaded."""
    if request.param == "scipy's loop":
        monkeypatch.setattr(_fast, "_kernel", lambda: None)
    else:
        from auditor.core._compiled import sosfilt_rows

        monkeypatch.setattr(_fast, "_kernel", lambda: sosfilt_rows)
    return request.param


@pytest.mark.parametrize("sos", _sos_cases(), ids=lambda s: f"{s.shape[0]}sections")
@pytest.mark.parametrize("shape", [(0,), (1,), (1, 3), (1000,), (1000, 1), (777, 3), (200, 2, 2)])
def test_compiled_sosfilt_is_scipys_bit_for_bit(sos, shape, path):
    rng = np.random.default_rng(sum(shape))
    x = rng.normal(0, 1, shape)
    if x.size == 0:  # scipy cannot reshape an empty signal; nothing to filter
        assert _fast.sosfilt(sos, x).shape == shape and _fast.sosfilt(sos, x, np.zeros((len(sos), 2))).shape == shape
        return
    assert np.array_equal(_fast.sosfilt(sos, x), signal.sosfilt(sos, x, axis=0))
    zi = rng.normal(0, 1, (sos.shape[0], 2) + shape[1:])
    ref = signal.sosfilt(sos, x, axis=0, zi=zi)[0]
    zi0 = zi.copy()
    assert np.array_equal(_fast.sosfilt(sos, x, zi), ref)
    assert np.array_equal(zi, zi0)  # the caller's state is not consumed


def test_compiled_sosfilt_extremes_and_strides(path):
    sos = signal.butter(3, 0.2, output="sos")
    rng = np.random.default_rng(9)
    for scale in (1e-300, 1e-160, 1.0, 1e150):  # subnormal-prone and huge, NaN-free
        x = rng.normal(0, scale, 500)
        assert np.array_equal(_fast.sosfilt(sos, x), signal.sosfilt(sos, x))
    x = rng.normal(0, 1, (600, 6))[::2, ::3]  # non-contiguous in both axes
    assert np.array_equal(_fast.sosfilt(sos, x), signal.sosfilt(sos, x, axis=0))
    x = np.full(300, 7.0)
    zi = signal.sosfilt_zi(sos) * x[0]  # the steady start filters() uses: a constant passes through
    np.testing.assert_allclose(_fast.sosfilt(sos, x, zi), 7.0, rtol=1e-12)


def test_compiled_sosfilt_refuses_unnormalised_sections():
    sos = signal.butter(2, 0.1, output="sos")
    sos[0, 3] = 2.0
    with pytest.raises(ValueError, match="a0 = 1"):
        _fast.sosfilt(sos, np.ones(10))


def _loaded_after(code):
    """Whether scipy.signal and numba are in a fresh interpreter's modules after ``code``."""
    prog = f"import sys\n{code}\nprint('scipy.signal' in sys.modules, 'numba' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", prog], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip().splitlines()[-1]


def test_check_of_the_sample_flight_imports_neither_scipy_signal_nor_numba():
    """Either import costs a short check more than its whole audit (0.7 s and 0.6 s)."""
    check = "from auditor.cli import main\nassert main(['check', 'samples/flight.tlog']) == 1"
    assert _loaded_after(check) == "False False"
    # the probe sees them when something does import them (the test can fail)
    freqs = "from cueing import filters\nfilters.highpass1(0.1).freqs([1.0])\nimport cueing._compiled"
    assert _loaded_after(freqs) == "True True"


def test_the_filter_runs_scipys_loop_checked():
    """On this scipy the private loop loads (the fast path is the one tested above), the check on
    load refuses a loop that is not the recursion, and the public fallback is the same arithmetic."""
    from auditor.core import sosfilter

    assert sosfilter._loop() is not sosfilter._public_loop
    assert sosfilter._works(sosfilter._private_loop()) and sosfilter._works(sosfilter._public_loop)

    def no_second_section(sos, x, zi):
        sosfilter._private_loop()(np.ascontiguousarray(sos[:1]), x, np.ascontiguousarray(zi[:, :1]))

    def raises(sos, x, zi):
        raise TypeError("a changed signature")

    assert not sosfilter._works(no_second_section) and not sosfilter._works(raises)
    sos = signal.butter(4, 0.1, output="sos")
    x = np.random.default_rng(2).normal(0, 1, (3, 400))
    zi = np.zeros((3, 2, 2))
    sosfilter._public_loop(sos, x, zi)
    assert np.array_equal(x, signal.sosfilt(sos, np.random.default_rng(2).normal(0, 1, (3, 400)), axis=-1))
