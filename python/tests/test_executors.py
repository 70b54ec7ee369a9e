"""Domain maps and synergy searches on a ``concurrent.futures.Executor`` (issue 33): the merged
document is the single-process one byte for byte, whatever the shards' size and the order they
come back in; shards that are duplicated, missing, damaged or of another spec, grid, slice or
search are refused by their fingerprints, never merged; a task that fails for another reason
than a slipc error is sent again, a bounded number of times. Dask's cluster is
``test_dask.py``."""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import threading

import pytest

import slipc
from slipc import executors
from conftest import SPECS

XY = {"x": (-0.5, 0.5), "y": (-0.5, 0.5)}
GRID = (9, 12)
STRIPES = 4
# The searches here decide conditions and properties only (fast); test_dask.py compares one
# with a domain map per candidate.
SYN_SLICE = None
OTHER_SLICE = {"x": (-4.0, 4.0), "y": (-3.0, 4.0)}


@pytest.fixture(scope="module")
def local(e1):
    """The single-process map every sharded one must equal."""
    return e1.domain(slice=XY, grid=GRID, stripes=STRIPES)


@pytest.fixture(scope="module")
def search():
    return slipc.load(SPECS / "synergy_search.slip").problem()


@pytest.fixture(scope="module")
def local_search(search):
    return search.synergies(slice=SYN_SLICE, grid=(3, 3))


@pytest.fixture(scope="module")
def shards(e1):
    """The bytes of the map's 2 shards, computed here."""
    return [(f"shard {i}/2", executors.domain_shard(e1, XY, GRID, STRIPES, (i, 2))) for i in (1, 2)]


@pytest.fixture(scope="module")
def syn_shards(search):
    return [(f"shard {i}/3", executors.synergies_shard(search, (i, 3), SYN_SLICE, (3, 3))) for i in (1, 2, 3)]


@pytest.mark.parametrize("shard_size", [1, 3, 4])
def test_a_thread_pool_gives_the_single_process_map(e1, local, shard_size):
    with cf.ThreadPoolExecutor(2) as ex:
        m = e1.domain(slice=XY, grid=GRID, stripes=STRIPES, executor=ex, shard_size=shard_size, threads=1)
    assert m._text == local._text
    assert (m.in_domain == local.in_domain).all() and m.summary == local.summary


def test_a_process_pool_gives_the_single_process_map_and_search(e1, local, search, local_search):
    # spawn: a forked child of a process whose rayon pool has started has no pool threads.
    with cf.ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as ex:
        m = e1.domain(slice=XY, grid=GRID, stripes=STRIPES, executor=ex, shard_size=1, threads=1)
        r = search.synergies(slice=SYN_SLICE, grid=(3, 3), executor=ex, shard_size=10, threads=1)
    assert m._text == local._text
    assert r.to_dict() == local_search.to_dict()


def test_overrides_are_echoed_as_in_one_process():
    p = slipc.load(SPECS / "e1.slip", set={"running.contact_speed": "7.9 m/s"}).problem()
    one = p.domain(slice=XY, grid=(5, 6), stripes=2)
    with cf.ThreadPoolExecutor(2) as ex:
        m = p.domain(slice=XY, grid=(5, 6), stripes=2, executor=ex, shard_size=1)
    assert '"overrides"' in one._text or '"set"' in one._text
    assert m._text == one._text


def test_shards_out_of_order_merge_to_the_same_bytes(e1, local, shards, search, local_search, syn_shards):
    m = executors.domain_merge(e1, shards[::-1], XY, GRID, STRIPES)
    assert m._text == local._text
    r = executors.synergies_merge(search, [syn_shards[2], syn_shards[0], syn_shards[1]], SYN_SLICE, (3, 3))
    assert r.to_dict() == local_search.to_dict()


def test_a_duplicated_domain_shard_is_refused(e1, shards):
    with pytest.raises(slipc.DomainMapError, match="stripe 0 appears in more than one shard"):
        executors.domain_merge(e1, [shards[0], shards[1], shards[0]], XY, GRID, STRIPES)


def test_a_missing_domain_shard_is_refused(e1, shards):
    with pytest.raises(slipc.DomainMapError, match="stripes 1, 3 are missing"):
        executors.domain_merge(e1, shards[:1], XY, GRID, STRIPES)


@pytest.mark.parametrize(
    "other",
    [
        {"grid": (9, 13)},
        {"slice": {"x": (-0.5, 0.5), "y": (-0.4, 0.5)}},
        {"stripes": 6},
    ],
)
def test_a_domain_shard_of_another_grid_slice_or_stripes_is_refused_by_its_fingerprint(e1, shards, other):
    args = {"slice": XY, "grid": GRID, "stripes": STRIPES, **other}
    foreign = executors.domain_shard(e1, args["slice"], args["grid"], args["stripes"], (2, 2))
    with pytest.raises(slipc.DomainMapError, match=r"shard 2/2 is a shard of another map \(fingerprint [0-9a-f]{16}; this map's is [0-9a-f]{16}\)"):
        executors.domain_merge(e1, [shards[0], ("shard 2/2", foreign)], XY, GRID, STRIPES)


def test_a_domain_shard_of_another_spec_is_refused(e1, shards):
    g = slipc.load(SPECS / "g.slip").problem()
    foreign = executors.domain_shard(g, XY, GRID, STRIPES, (2, 2))
    with pytest.raises(slipc.DomainMapError, match="another map.*fingerprint"):
        executors.domain_merge(e1, [shards[0], ("shard 2/2", foreign)], XY, GRID, STRIPES)
    # Nor does a set of shards that agree among themselves pass for this map.
    mine = [("a", executors.domain_shard(g, XY, GRID, STRIPES, (i, 2))) for i in (1, 2)]
    with pytest.raises(slipc.DomainMapError, match="another map"):
        executors.domain_merge(e1, mine, XY, GRID, STRIPES)


def test_a_damaged_domain_shard_is_refused(e1, shards):
    name, b = shards[1]
    damaged = b[:100] + bytes([b[100] ^ 1]) + b[101:]
    with pytest.raises(slipc.DomainMapError, match="shard 2/2"):
        executors.domain_merge(e1, [shards[0], (name, damaged)], XY, GRID, STRIPES)


def test_synergy_shards_duplicated_missing_or_foreign_are_refused(search, syn_shards):
    with pytest.raises(slipc.UsageError, match="shard 1/3 is given twice"):
        executors.synergies_merge(search, [syn_shards[0], syn_shards[0], syn_shards[1], syn_shards[2]], SYN_SLICE, (3, 3))
    with pytest.raises(slipc.UsageError, match="shard 3/3 is missing"):
        executors.synergies_merge(search, syn_shards[:2], SYN_SLICE, (3, 3))
    other = executors.synergies_shard(search, (3, 3), SYN_SLICE, (3, 4), runs=2, noise={"x": 0.01})
    with pytest.raises(slipc.UsageError, match=r"shard 3/3 is a shard of another search \(fingerprint [0-9a-f]{16}; this search's is [0-9a-f]{16}\)"):
        executors.synergies_merge(search, [syn_shards[0], syn_shards[1], ("shard 3/3", other)], SYN_SLICE, (3, 3))
    # Every shard of another search, agreeing among themselves: still not this search.
    with pytest.raises(slipc.UsageError, match="another search"):
        executors.synergies_merge(search, syn_shards, OTHER_SLICE, (3, 3))
    with pytest.raises(slipc.UsageError, match="another search"):
        executors.synergies_merge(search, syn_shards, SYN_SLICE, (3, 3), runs=2, noise={"x": 0.01})


class Flaky(cf.ThreadPoolExecutor):
    """A pool whose tasks fail as a lost worker's do (``ConnectionError``) the first
    ``failures`` times a shard is sent."""

    def __init__(self, failures: int, shard: int = 1):
        super().__init__(2)
        self.failures, self.shard, self.sent = failures, shard, []
        self.lock = threading.Lock()

    def submit(self, fn, payload, shard, attempt):
        with self.lock:
            self.sent.append(shard)
            fail = shard[0] == self.shard and self.sent.count(shard) <= self.failures

        def run():
            if fail:
                raise ConnectionError("the worker went away")
            return fn(payload, shard, attempt)

        return super().submit(run)


def test_a_shard_whose_task_was_lost_is_sent_again(e1, local):
    with Flaky(failures=2) as ex:
        m = e1.domain(slice=XY, grid=GRID, stripes=STRIPES, executor=ex, shard_size=2, retries=2)
    assert m._text == local._text
    assert ex.sent.count((1, 2)) == 3 and ex.sent.count((2, 2)) == 1


def test_retries_are_bounded(e1):
    with Flaky(failures=10) as ex:
        with pytest.raises(executors.ShardError, match="shard 1/2 failed 2 times, the last with ConnectionError") as e:
            e1.domain(slice=XY, grid=GRID, stripes=STRIPES, executor=ex, shard_size=2, retries=1)
    assert e.value.attempts == 2 and isinstance(e.value.__cause__, ConnectionError)
    assert ex.sent.count((1, 2)) == 2


def test_a_slipc_error_in_a_task_is_not_retried(e1):
    with Flaky(failures=0) as ex:
        with pytest.raises(slipc.SlipcError, match="stripes"):
            # 13 stripes for 12 rows: every shard's task refuses it.
            e1.domain(slice=XY, grid=GRID, stripes=13, executor=ex, shard_size=13)
    assert ex.sent == [(1, 1)]


def test_a_broken_process_pool_is_a_clear_error(e1):
    ex = cf.ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"))
    try:
        executors._TEST_KILL_ONCE = None
        import tempfile, os

        with tempfile.TemporaryDirectory(prefix="slipc-kill") as d:
            executors._TEST_KILL_ONCE = os.path.join(d, "killed")
            with pytest.raises(executors.ShardError, match="ProcessPoolExecutor is broken once one of its workers dies"):
                e1.domain(slice=XY, grid=GRID, stripes=STRIPES, executor=ex, shard_size=2)
            assert os.path.exists(executors._TEST_KILL_ONCE)
    finally:
        executors._TEST_KILL_ONCE = None
        ex.shutdown(wait=False, cancel_futures=True)


def test_progress_counts_shards(e1):
    seen = []
    with cf.ThreadPoolExecutor(2) as ex:
        e1.domain(slice=XY, grid=GRID, stripes=STRIPES, executor=ex, shard_size=1, progress=lambda d, t: seen.append((d, t)))
    assert seen == [(1, 4), (2, 4), (3, 4), (4, 4)]

    class Bar:
        total = None

        def __init__(self):
            self.n, self.postfix = 0, []

        def update(self, k):
            self.n += k

        def set_postfix_str(self, s):
            self.postfix.append(s)

    bar = Bar()
    with cf.ThreadPoolExecutor(2) as ex:
        e1.domain(slice=XY, grid=GRID, stripes=STRIPES, executor=ex, shard_size=2, progress=bar)
    assert bar.total == 2 and bar.n == 2 and all(s.endswith(" points/s") for s in bar.postfix)


def test_executor_arguments_are_checked(e1):
    with cf.ThreadPoolExecutor(1) as ex:
        with pytest.raises(slipc.UsageError, match="shard, checkpoint and resume are for one process"):
            e1.domain(slice=XY, grid=GRID, stripes=2, executor=ex, shard=(1, 2))
        with pytest.raises(slipc.UsageError, match="shard_size must be a whole number >= 1"):
            e1.domain(slice=XY, grid=GRID, stripes=2, executor=ex, shard_size=0)
        with pytest.raises(slipc.UsageError, match="retries must be a whole number"):
            e1.domain(slice=XY, grid=GRID, stripes=2, executor=ex, retries=-1)
    with pytest.raises(slipc.UsageError, match="need an executor"):
        e1.domain(slice=XY, grid=GRID, shard_size=2)
    with pytest.raises(TypeError, match="concurrent.futures.Executor"):
        e1.domain(slice=XY, grid=GRID, stripes=2, executor=object())
    with cf.ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("fork")) as ex:
        with pytest.raises(slipc.UsageError, match="forks its workers"):
            e1.domain(slice=XY, grid=GRID, stripes=2, executor=ex)


FIT_SPEC = SPECS / "fit_e1_family.slip"


@pytest.fixture(scope="module")
def fit_problem():
    return slipc.load(FIT_SPEC).problem()


@pytest.fixture(scope="module")
def fit_data(fit_problem, tmp_path_factory):
    out = tmp_path_factory.mktemp("fit") / "e1.csv"
    fit_problem.synthesize(12, truth={"a": 0.3}, noise={"kc": 200, "theta": 0.002}, seed=3, out=out)
    return out


def _outcomes(p, data, starts):
    d = slipc._slipc._fit_read(str(data))
    return d, [slipc._slipc._fit_start(p._p, d, None, starts, 50, k) for k in range(starts)]


@pytest.mark.parametrize("starts", [1, 3, 5])
def test_a_fits_starts_on_an_executor_give_the_one_process_report(fit_problem, fit_data, starts):
    local = fit_problem.fit(fit_data, starts=starts)
    with cf.ThreadPoolExecutor(2) as ex:
        seen = []
        got = fit_problem.fit(fit_data, starts=starts, executor=ex, progress=lambda d, t: seen.append((d, t)))
    assert got.to_dict() == local.to_dict()
    assert seen[-1] == (starts, starts)


def test_a_declared_fits_starts_on_an_executor_give_the_one_process_report(tmp_path):
    # A problem on a declared model: its starts are tasks as the built-in's are, each worker
    # lowering the declared problem from the spec's text.
    p = slipc.load(SPECS / "models" / "damped_slip.slip").declared_problem("e1_family")
    data = tmp_path / "damped.csv"
    p.synthesize(4, truth={"a": 0.3}, noise={"kc": 200, "kd": 200, "theta": 0.002, "phi": 0.002}, seed=1, out=data)
    local = p.fit(data, starts=2, max_iterations=5)
    with cf.ThreadPoolExecutor(2) as ex:
        got = p.fit(data, starts=2, max_iterations=5, executor=ex)
    assert got.to_dict() == local.to_dict()


def test_a_fits_outcomes_out_of_order_give_the_same_report_and_foreign_ones_are_refused(fit_problem, fit_data, tmp_path):
    local = fit_problem.fit(fit_data, starts=3).to_dict()
    d, outs = _outcomes(fit_problem, fit_data, 3)
    import json

    text = slipc._slipc._fit_from_starts(fit_problem._p, d, None, 3, 50, outs[::-1])
    assert json.loads(text) == local
    with pytest.raises(slipc.UsageError, match=r"need each of the fit's 3 starts \(0 to 2\) once"):
        slipc._slipc._fit_from_starts(fit_problem._p, d, None, 3, 50, [outs[0], outs[0], outs[2]])
    with pytest.raises(slipc.UsageError, match="need each of the fit's 3 starts"):
        slipc._slipc._fit_from_starts(fit_problem._p, d, None, 3, 50, outs[:2])
    # Other data: the same starts, but another fit.
    other = tmp_path / "other.csv"
    fit_problem.synthesize(12, truth={"a": 0.3}, noise={"kc": 200, "theta": 0.002}, seed=4, out=other)
    _, foreign = _outcomes(fit_problem, other, 3)
    with pytest.raises(slipc.UsageError, match=r"start outcome 2 is of another fit \(fingerprint [0-9a-f]{16}; this fit's is [0-9a-f]{16}\)"):
        slipc._slipc._fit_from_starts(fit_problem._p, d, None, 3, 50, [outs[0], foreign[1], outs[2]])
    with pytest.raises(slipc.UsageError, match="another fit"):
        slipc._slipc._fit_from_starts(fit_problem._p, d, None, 5, 50, outs)


def test_a_fit_on_a_process_pool_and_its_errors(fit_problem, fit_data, tmp_path):
    local = fit_problem.fit(fit_data, starts=3).to_dict()
    with cf.ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as ex:
        assert fit_problem.fit(fit_data, starts=3, executor=ex).to_dict() == local
        e1 = slipc.load(SPECS / "e1.slip").problem()
        with pytest.raises(slipc.UsageError, match="declares no parameters"):
            e1.fit(fit_data, executor=ex)
        with pytest.raises(slipc.UsageError, match="compare"):
            fit_problem.fit(fit_data, executor=ex, compare=[fit_problem])
    bad = tmp_path / "bad.csv"
    bad.write_text("x,xd,y,yd,z,theta0\n0,1,abc,0,0.9,0.4\n")
    with cf.ThreadPoolExecutor(1) as ex:
        with pytest.raises(slipc.ObservationsError) as info:
            fit_problem.fit(bad, executor=ex)
    assert (info.value.line, info.value.column) == (2, 3)


def test_a_declared_models_domain_on_an_executor_is_the_single_run():
    """A declared model's map sharded on a process pool (the workers load the spec and pick the
    declared problem by name) is the single process's, byte for byte."""
    p = slipc.load(SPECS / "models" / "slip3d.slip").declared_problem("e1")
    xy = {"x": (-0.5, 0.5), "y": (-0.5, 0.5)}
    one = p.domain(slice=xy, grid=(3, 4), stripes=2)
    with cf.ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as ex:
        sharded = p.domain(slice=xy, grid=(3, 4), stripes=2, executor=ex, shard_size=1)
    assert sharded.to_dict() == one.to_dict()


def test_a_declared_search_on_an_executor_is_the_single_process_report(tmp_path):
    # The walker's speed problem with a family over its controls (as test_synergies.py): its
    # 15 candidates' conditions and properties, in shards of 4 on a thread pool and of 7 on
    # processes (a domain per candidate is test_synergies.py's, in one process).
    text = (SPECS / "models" / "walker.slip").read_text()
    written = "    synergies {\n        k[0] = k*\n        theta[1] = theta*\n    }\n"
    assert written in text
    spec = tmp_path / "walker_search.slip"
    spec.write_text(text.replace(written, "    family {\n        hold\n        pairs\n    }\n", 1))
    p = slipc.load(spec).declared_problem("speed")
    one = p.synergies(threads=1)
    assert one.to_dict()["count"] == 15
    with cf.ThreadPoolExecutor(2) as pool:
        assert p.synergies(executor=pool, shard_size=4).to_dict() == one.to_dict()
    ctx = multiprocessing.get_context("spawn")
    with cf.ProcessPoolExecutor(2, mp_context=ctx) as pool:
        assert p.synergies(executor=pool, shard_size=7).to_dict() == one.to_dict()
    shards = [(f"shard {i}/2", executors.synergies_shard(p, (i, 2))) for i in (1, 2)]
    assert executors.synergies_merge(p, shards).to_dict() == one.to_dict()
    # With each law's robustness (the declared study's), on the executor too.
    robust = dict(runs=3, steps=2, noise={"xd": "2cm/s"}, seed=4)
    alone = p.synergies(threads=1, **robust).to_dict()
    assert any(c["robustness"] is not None for c in alone["candidates"])
    with cf.ThreadPoolExecutor(2) as pool:
        assert p.synergies(executor=pool, shard_size=5, **robust).to_dict() == alone
    # Shards of a search without a domain are not those of one with it.
    with pytest.raises(slipc.UsageError, match="another search"):
        executors.synergies_merge(p, shards, {"xd": (-0.02, 0.02), "zd": (-0.01, 0.01)}, (3, 3))
    with pytest.raises(slipc.UsageError, match="shard_size, retries and progress need an executor"):
        p.synergies(shard_size=3)
