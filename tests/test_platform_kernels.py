"""The fast kernels against their plain references, and the results' promises.

``auditor.platform._fast``, ``auditor.core.chunks.about_point`` and
``cueing._fast`` hold the speed machinery; beside each stays a plain numpy
reference of the same equations (written to be read against the paper).
The kernels must equal them to 1e-12 relative, on random and edge inputs,
one chunk or many.
"""

import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _motion import random_motion

import cueing
from auditor.core import chunks, frames
from auditor.core.demand import PlatformDemand, _about_point_reference, demand_about_point
from auditor.core.errors import ShapeError
from auditor.platform import _compiled as _compiled_kernels
from auditor.platform import _fast, inverse_dynamics, inverse_kinematics, load_platform
from auditor.platform.dynamics import SINGULAR_CONDITION, _exact_condition, reference_forces
from auditor.platform.kinematics import reference_kinematics, reference_structure_matrices, structure_matrices
from cueing import _fast as cueing_fast

KIN_FIELDS = (
    "length",
    "speed",
    "acceleration",
    "axis",
    "omega_leg",
    "alpha_leg",
    "rho_base",
    "R_platform2base",
    "omega_platform",
    "alpha_platform",
    "a_base",
)


@pytest.fixture(scope="module")
def platform():
    return load_platform()


@pytest.fixture(params=["compiled", "numpy"])
def path(request, monkeypatch):
    """Run the model's chunks through the compiled kernels (from one sample on) or numpy only."""
    compiled = request.param == "compiled"
    monkeypatch.setattr(_fast, "COMPILED_MIN_SAMPLES", 1 if compiled else sys.maxsize)
    _force_compiled(monkeypatch)
    return request.param


def _force_compiled(monkeypatch):
    """Every model call as if its caller asked for the compiled kernels (``compiled=True``); chunks
    below ``COMPILED_MIN_SAMPLES`` still take the numpy path."""
    choose = _fast.compiled
    monkeypatch.setattr(_fast, "compiled", lambda n, wanted: choose(n, True))


def close(kernel, reference):
    """Equal to 1e-12 relative to the reference's largest magnitude."""
    kernel, reference = np.asarray(kernel), np.asarray(reference)
    assert kernel.shape == reference.shape
    scale = np.abs(reference).max(initial=0.0)
    np.testing.assert_allclose(kernel, reference, rtol=1e-12, atol=1e-12 * scale)


def _demands(platform):
    """Random motions (small, and large angles), rest at home, one sample, and
    a motion longer than one chunk (edges at the chunk boundaries)."""
    rng = np.random.default_rng(7)
    small, _ = random_motion(rng, np.linspace(0, 10, 300), platform.home, 0.05, 0.3, 5)
    large, _ = random_motion(rng, np.linspace(0, 10, 300), platform.home, 0.1, 1.2, 20)
    long, _ = random_motion(rng, np.linspace(0, 100, chunks.CHUNK + 123), platform.home, 0.05, 0.3, 5)
    return {
        "small": small,
        "large angles": large,
        "home at rest": platform.home_demand,
        "one sample": small.rows(slice(5, 6)),
        "several chunks": long,
    }


@pytest.mark.parametrize("case", ["small", "large angles", "home at rest", "one sample", "several chunks"])
def test_kinematics_kernel_equals_reference(platform, case, path):
    demand = _demands(platform)[case]
    kin, ref = inverse_kinematics(platform, demand), reference_kinematics(platform, demand)
    for name in KIN_FIELDS:
        close(getattr(kin, name), getattr(ref, name))
    A, u = structure_matrices(platform, kin)
    A_ref, u_ref = reference_structure_matrices(platform, ref)
    close(A, A_ref)
    close(u, u_ref)


@pytest.mark.parametrize("model", ["paper", "exact"])
@pytest.mark.parametrize("case", ["small", "large angles", "home at rest", "one sample", "several chunks"])
def test_force_kernels_equal_reference(platform, case, model, path):
    demand = _demands(platform)[case]
    forces = inverse_dynamics(platform, demand, model, condition=False).force
    close(forces, reference_forces(platform, reference_kinematics(platform, demand), model))


def _near_singular(platform, n_roll=50):
    """Static poses at yaw = 90 deg + delta (singular at delta = 0, roll 0),
    delta from 0.1 down to 0, each with rolls of -0.2..0.2 rad."""
    delta = np.repeat([1e-1, 1e-2, 1e-3, 1e-4, 1e-6, 1e-8, 1e-12, 0.0], n_roll)
    pose = np.tile(platform.home, (delta.size, 1))
    pose[:, 5] += np.pi / 2 + delta
    pose[:, 3] += np.tile(np.linspace(-0.2, 0.2, n_roll), delta.size // n_roll)
    pose[::n_roll, 3] = 0.0  # the singular pose itself among them
    return PlatformDemand.static(np.arange(delta.size) * 0.01, pose[:, :3], pose[:, 3:])


def assert_condition_close(got, want):
    """Condition numbers equal to 1e-12 relative where ``want`` < 450, else to
    10 eps cond: an SVD (numpy's as well as the kernel's) finds sigma_min to
    about eps sigma_max absolute, so the ratio itself is no more accurate
    than that. Beyond 1e13 both are only "singular" and must agree on that."""
    got, want = np.asarray(got), np.asarray(want)
    assert got.shape == want.shape
    valued = want < 1e13
    rtol = np.maximum(1e-12, 10 * np.finfo(float).eps * want[valued])
    assert np.all(np.abs(got[valued] - want[valued]) <= rtol * want[valued])
    assert np.all(got[~valued] > SINGULAR_CONDITION)


@pytest.mark.parametrize("case", ["small", "large angles", "home at rest", "one sample", "several chunks", "singular"])
@pytest.mark.parametrize("model", ["paper", "exact"])
def test_compiled_dynamics_equal_numpy_path(platform, case, model, monkeypatch):
    """Forces, joint forces and condition numbers (exact and certified) of the
    compiled kernels against the numpy path and the SVD reference."""
    demand = _near_singular(platform) if case == "singular" else _demands(platform)[case]
    threshold = 10 * platform.home_condition
    runs = {}
    _force_compiled(monkeypatch)
    for name, least in (("compiled", 1), ("numpy", sys.maxsize)):
        monkeypatch.setattr(_fast, "COMPILED_MIN_SAMPLES", least)
        runs[name] = [
            inverse_dynamics(platform, demand, model, condition=False),
            inverse_dynamics(platform, demand, model),
            inverse_dynamics(platform, demand, model, certify_below=threshold),
        ]
    A, _ = structure_matrices(platform, runs["numpy"][0].kinematics)
    svd = _exact_condition(A)
    # Two solvers agree to about eps cond relative: 1e-12 where cond < 450
    # (every pose but the near-singular ones), else per sample to 10 eps cond.
    well = svd < 450
    for got, want in zip(runs["compiled"], runs["numpy"]):
        finite = np.isfinite(want.force)
        np.testing.assert_array_equal(np.isfinite(got.force), finite)
        close(got.force[well & finite.all(axis=1)], want.force[well & finite.all(axis=1)])
        close(got.joint_force[well & finite.all(axis=1)], want.joint_force[well & finite.all(axis=1)])
        ill = ~well & finite.all(axis=1)
        scale = np.abs(want.force[ill]).max(axis=1, keepdims=True)
        assert np.all(np.abs(got.force[ill] - want.force[ill]) <= 10 * np.finfo(float).eps * svd[ill, None] * scale)
        if want.condition is not None:
            assert_condition_close(got.condition, want.condition)
    assert_condition_close(runs["compiled"][1].condition, svd)
    # certified: exact wherever the bound does not prove the pose below the threshold
    cert = runs["compiled"][2].condition
    assert np.all(cert >= runs["compiled"][1].condition * (1 - 1e-12))
    exact_there = cert > threshold
    assert_condition_close(cert[exact_there], svd[exact_there])


@pytest.mark.parametrize("log_cond", [0, 2, 4, 6, 8, 10, 12, 14, 16, 18])
def test_compiled_condition_equals_svd(log_cond):
    """The Jacobi SVD on matrices of prescribed singular values, well
    conditioned to numerically singular, and exactly singular ones."""
    rng = np.random.default_rng(log_cond)
    U, V = (np.linalg.qr(rng.normal(size=(300, 6, 6)))[0] for _ in range(2))
    sv = np.logspace(0, -log_cond, 6) * rng.uniform(0.01, 100, (300, 1))
    A = np.einsum("nij,nj,nkj->nik", U, sv, V)
    A[-1, :, 2] = 0.0  # exactly singular
    A[-2] = np.outer(rng.normal(size=6), rng.normal(size=6))  # rank one
    jit = _compiled_kernels
    got = _fast.compiled_condition(jit, A)
    assert_condition_close(got, _exact_condition(A))
    assert got[-1] == np.inf or got[-1] > 1e15


@pytest.mark.parametrize("case", ["small", "large angles", "one sample", "several chunks"])
def test_about_point_kernel_equals_reference(platform, case):
    d = _demands(platform)[case]
    c = np.array([0.05, -0.02, -0.3])
    moved = demand_about_point(d, c)
    for got, want in zip((moved.p_base, moved.v_base, moved.a_base), _about_point_reference(d, c)):
        close(got, want)


@pytest.mark.parametrize("n", [0, 1, 1000, cueing_fast.CHUNK * 2 + 17])
def test_cueing_rotation_kernel_equals_rotate(n):
    rng = np.random.default_rng(n)
    rpy, v = rng.uniform(-3, 3, (n, 3)), rng.normal(0, 10, (n, 3))
    got = cueing_fast.rotated(rpy, v)
    assert got.flags.c_contiguous
    np.testing.assert_array_equal(got, frames.rotate(rpy, v)[0])


@pytest.mark.filterwarnings("ignore:overflow:RuntimeWarning", "ignore:invalid value:RuntimeWarning")  # the threads'
@pytest.mark.parametrize("n", [1, 1000, 20000])
def test_moved_demand_is_read_only_and_checked_at_every_length(platform, n):
    d, _ = random_motion(np.random.default_rng(n), np.linspace(0, n / 100, n), platform.home)
    moved = demand_about_point(d, platform.payload.cg)
    for name in PlatformDemand.__dataclass_fields__:
        assert not getattr(moved, name).flags.writeable, name
    with pytest.raises(ShapeError, match="finite"), np.errstate(all="ignore"):
        demand_about_point(
            PlatformDemand(d.t_s, d.p_base, d.rpy, d.v_base, d.rpy_rate * 1e300, d.a_base, d.rpy_acc), [0, 0, 1e10]
        )


def test_rows_are_read_only_and_refuse_disorder(platform):
    d, _ = random_motion(np.random.default_rng(1), np.linspace(0, 1, 50), platform.home)
    for idx in (slice(3, 9), np.array([1, 4, 7]), np.arange(50) % 2 == 0):
        part = d.rows(idx)
        assert not part.p_base.flags.writeable
    np.testing.assert_array_equal(d.rows(np.array([1, 4, 7])).t_s, d.t_s[[1, 4, 7]])
    with pytest.raises(ShapeError, match="increasing"):
        d.rows(np.array([4, 1]))
    with pytest.raises(ShapeError, match="positive step"):
        d.rows(slice(None, None, -1))
    copy = pickle.loads(pickle.dumps(d))  # as a batch worker receives it
    np.testing.assert_array_equal(copy.a_base, d.a_base)
    assert not any(getattr(copy, f).flags.writeable for f in PlatformDemand.__dataclass_fields__)


@pytest.mark.parametrize("n", [1, 3000, chunks.CHUNK * 2 + 5])
def test_result_layout_is_the_documented_one_at_every_length(platform, n):
    d, _ = random_motion(np.random.default_rng(n), np.linspace(0, n / 100, n), platform.home)
    loads = inverse_dynamics(platform, d)
    kin = loads.kinematics
    for name in ("axis", "omega_leg", "alpha_leg", "rho_base"):  # component-major, documented
        assert np.moveaxis(getattr(kin, name), -1, 0).flags.c_contiguous, name
    assert np.moveaxis(loads.joint_force, -1, 0).flags.c_contiguous
    for name in ("length", "speed", "acceleration", "R_platform2base", "omega_platform", "alpha_platform"):
        assert getattr(kin, name).flags.c_contiguous, name
    assert loads.force.flags.c_contiguous and loads.condition.flags.c_contiguous


def test_certify_below_needs_condition(platform):
    with pytest.raises(ValueError, match="certify_below"):
        inverse_dynamics(platform, platform.home_demand, condition=False, certify_below=100.0)


def test_home_is_computed_once_and_agrees(platform):
    assert platform.home_demand is platform.home_demand
    assert not platform.home_structure.flags.writeable
    assert platform.home_condition == pytest.approx(float(np.linalg.cond(platform.home_structure)), rel=1e-15)
    assert platform.home_condition == pytest.approx(inverse_dynamics(platform, platform.home_demand).condition[0])
    c = platform.payload.cg
    R = frames.matrices_from_rpy(platform.home[None, 3:])[0]
    np.testing.assert_array_equal(platform.point_at_home(c), platform.home[:3] + R @ c)


def test_cueing_does_not_load_the_model_or_use_its_chunking():
    code = (
        "import sys, cueing; bad = [m for m in sys.modules if m.startswith(('auditor.platform', 'auditor.logs'))];"
        " print(bad); sys.exit(1 if bad else 0)"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr
    # its pointwise chunks are its own (cueing._fast), not the model's map_chunks
    for path in Path(cueing.__file__).parent.glob("*.py"):
        text = path.read_text()
        assert "core.chunks" not in text and "import chunks" not in text and "map_chunks" not in text, path.name


def test_numba_loads_only_when_asked_for():
    """However much the model evaluates, numba is not imported until a caller
    asks for the compiled kernels: the path is the call's choice, not the
    process's history, so an input gives the same numbers in every process."""
    code = (
        "import sys, numpy as np; from auditor.platform import load_platform, inverse_dynamics, PlatformDemand;"
        " pf = load_platform(); inverse_dynamics(pf, pf.home_demand);"
        " d = PlatformDemand.static(np.arange(50_000) * 0.01, pf.home[:3], pf.home[3:]);"
        " [inverse_dynamics(pf, d, certify_below=100.0) for _ in range(3)]; before = 'numba' in sys.modules;"
        " inverse_dynamics(pf, d, compiled=True); print(before, 'numba' in sys.modules)"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["False", "True"]
