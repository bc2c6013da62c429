"""Fixtures shared by several test modules."""

import pytest
from _reports import make_result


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
