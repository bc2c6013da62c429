"""Fixtures shared by several test modules, and the number of test workers."""

import os

import pytest
from _reports import make_result


def pytest_xdist_auto_num_workers(config):
    """``-n auto`` (pyproject.toml's addopts): one pytest-xdist worker more than this process's cores,
    unless ``PYTEST_XDIST_AUTO_NUM_WORKERS`` sets the count (then pytest-xdist's own hook reads it).

    Part of the suite waits in real time, not on a core: replays paced at their frame rate, the
    emulator's engage and park, the service's time limits. A worker more keeps the cores busy while
    one waits.
    """
    if "PYTEST_XDIST_AUTO_NUM_WORKERS" in os.environ:
        return None
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    return cores + 1


@pytest.fixture(scope="module")
def failing():
    """A failing AuditResult built from constructed series (see _reports)."""
    return make_result(failing=True)


@pytest.fixture(scope="module")
def passing():
    """A passing AuditResult built from constructed series."""
    return make_result(failing=False)


@pytest.fixture(scope="session")
def dask_cluster():
    """One Dask ``LocalCluster`` of two worker processes (one thread each) for every test that sends work
    to a scheduler (batch and serve): starting one costs seconds of CPU, its workers import the audit
    once. Session-scoped: each pytest-xdist worker that runs such a test starts one."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as c:
        yield c
