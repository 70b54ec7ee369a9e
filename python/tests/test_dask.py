"""Domain maps and synergy searches on a Dask ``LocalCluster(n_workers=2)`` (issue 33): the
results equal the single-process ones byte for byte, and a shard whose worker is killed is
computed again, with the same result, whether Dask moves the task itself or (with
``allowed-failures: 0``, where Dask gives up at once with ``KilledWorker``) slipc sends it
again. ``.ci/run`` installs ``dask[distributed]``: under ``CI`` a missing Dask fails the run."""

from __future__ import annotations

import os

import pytest

from conftest import SPECS, importorskip_unless_ci

importorskip_unless_ci("distributed")

import dask  # noqa: E402
from distributed import Client, LocalCluster  # noqa: E402

import slipc  # noqa: E402
from slipc import executors  # noqa: E402

XY = {"x": (-0.5, 0.5), "y": (-0.5, 0.5)}
GRID = (9, 12)
STRIPES = 4
SYN_SLICE = {"x": (-4.0, 4.0), "y": (-4.0, 4.0)}


def _cluster(**config):
    with dask.config.set(config):
        cluster = LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0", silence_logs=40
        )
    return cluster, Client(cluster)


@pytest.fixture(scope="module")
def client():
    cluster, c = _cluster()
    yield c
    c.close()
    cluster.close()


@pytest.fixture(scope="module")
def local(e1):
    return e1.domain(slice=XY, grid=GRID, stripes=STRIPES)


@pytest.fixture(scope="module")
def search():
    return slipc.load(SPECS / "synergy_search.slip").problem()


@pytest.fixture(scope="module")
def local_search(search):
    return search.synergies(slice=SYN_SLICE, grid=(3, 3))


def _workers_used(client):
    return sum(1 for v in client.run(lambda: len(executors._PROBLEMS)).values() if v)


def test_two_workers_give_the_single_process_map(client, e1, local):
    assert len(client.scheduler_info()["workers"]) == 2
    m = e1.domain(slice=XY, grid=GRID, stripes=STRIPES, executor=client.get_executor(), shard_size=1, threads=1)
    assert m._text == local._text
    assert _workers_used(client) == 2


def test_two_workers_give_the_single_process_search(client, search, local_search):
    r = search.synergies(slice=SYN_SLICE, grid=(3, 3), executor=client.get_executor(), shard_size=7, threads=1)
    assert r.to_dict() == local_search.to_dict()


def test_a_killed_workers_shard_is_moved_by_dask_and_the_map_is_unchanged(client, e1, local, tmp_path, monkeypatch):
    marker = tmp_path / "killed"
    monkeypatch.setattr(executors, "_TEST_KILL_ONCE", str(marker))
    m = e1.domain(slice=XY, grid=GRID, stripes=STRIPES, executor=client.get_executor(), shard_size=1, threads=1)
    assert marker.exists(), "no worker was killed: the test tested nothing"
    assert m._text == local._text


def test_a_killed_worker_that_dask_gives_up_on_is_retried_by_slipc(e1, local, search, tmp_path, monkeypatch):
    cluster, client = _cluster(**{"distributed.scheduler.allowed-failures": 0})
    try:
        marker = tmp_path / "killed"
        monkeypatch.setattr(executors, "_TEST_KILL_ONCE", str(marker))
        m = e1.domain(slice=XY, grid=GRID, stripes=STRIPES, executor=client.get_executor(), shard_size=2, threads=1)
        assert marker.exists()
        assert m._text == local._text
        # Without slipc's retry the same kill is Dask's KilledWorker.
        marker2 = tmp_path / "killed-again"
        monkeypatch.setattr(executors, "_TEST_KILL_ONCE", str(marker2))
        with pytest.raises(executors.ShardError, match="KilledWorker") as e:
            search.synergies(executor=client.get_executor(), shard_size=7, retries=0)
        assert marker2.exists() and e.value.attempts == 1
        marker3 = tmp_path / "killed-a-third-time"
        monkeypatch.setattr(executors, "_TEST_KILL_ONCE", str(marker3))
        r = search.synergies(executor=client.get_executor(), shard_size=7)
        assert marker3.exists()
        assert r.to_dict() == search.synergies().to_dict()
    finally:
        client.close()
        cluster.close()
