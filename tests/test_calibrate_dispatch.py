"""Where the calibration's simulations run: in this process, a process pool, Dask.

The reference is the serial path (every measurement's generator driven here, its runs
batched by :func:`vibelab.drive.simulate_batch`, itself bit-identical to single
``simulate`` runs): a pool or a Dask cluster must give the same floats, bit for bit, and
do it in a few tasks per worker per evaluation (the round trips are what made the Dask
path slower than the pool), with the rig and targets sent once.
"""

from __future__ import annotations

import pickle
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from vibelab.io.manifests import load_rig
from vibelab.pipeline import simulation_executor
from vibelab.twin import calibrate as cal
from vibelab.twin.calibrate import Target

RIG = "data/rig.toml"


@pytest.fixture(scope="module")
def rig():
    return load_rig(RIG)


@pytest.fixture(scope="module")
def targets():
    # cheap runs of every kind a round has: a ring-down (20 kHz, fitted), two jump
    # searches (a chain of trials), a shortfall, and a target with params (a mapping
    # proxy, which plain pickle refuses)
    return [
        Target("ring_frequency_hz", "motor", 40.0, 1.0),
        Target("ring_decay_ratio", "motor", 0.1, 0.05),
        Target("max_jump_rad_s", "motor", 30.0, 1.0, at=0.0),
        Target("max_jump_rad_s", "drive", 30.0, 1.0, at=4.0,
               params={"hold_target_s": 0.3}),
        Target("velocity_shortfall_rad_s", "motor", 0.1, 0.1, at=10.0),
    ]


SETS = [{}, {"rotor_inertia_kg_m2": 7e-5, "current_a": 2.2},
        {"detent_torque_nm": 0.05, "carriage_mass_kg": 3.0}]


@pytest.fixture(scope="module")
def serial(rig, targets):
    return cal._evaluate(rig, targets, SETS, threads=1)


class Counting:
    """An executor that counts what it is asked to do (threads: no pickling)."""

    def __init__(self, workers=2, client=False):
        self._pool = ThreadPoolExecutor(max_workers=workers)
        self._max_workers = workers
        self.submits = 0
        self.scatters = 0
        if client:  # a Dask client's surface: scatter, nthreads
            self.scatter = self._scatter
            self.nthreads = lambda: {f"w{i}": 1 for i in range(workers)}

    def submit(self, fn, *args, **kwargs):
        self.submits += 1
        # what a worker would receive: a scattered future resolved, every argument
        # through pickle
        args = [a.result() if hasattr(a, "result") else a for a in args]
        return self._pool.submit(fn, *pickle.loads(pickle.dumps(args)), **kwargs)

    def _scatter(self, data, broadcast=False, hash=True):
        assert broadcast and not hash  # every worker gets the rig once, under a new key
        self.scatters += 1
        return self._pool.submit(lambda: data)


def test_serial_values_are_finite(serial):
    # the reference measures something on every set (else bit-equality is vacuous)
    assert serial.shape == (len(SETS), 5)
    assert np.isfinite(serial).all()
    assert len({tuple(row) for row in serial}) == len(SETS)


def test_pool_is_bit_identical_in_few_tasks(rig, targets, serial):
    with simulation_executor(2) as ex:
        there = cal._evaluate(rig, targets, SETS, executor=ex)
    assert np.array_equal(there, serial)


def test_tasks_per_evaluation(rig, targets, serial):
    # 3 sets x 4 measurements = 12 jobs on 2 workers: at most TASKS_PER_WORKER * 2
    # tasks for the whole evaluation (the per-round dispatch submitted one or more per
    # round of every jump search, dozens here), each task a share of every kind
    ex = Counting(workers=2)
    got = cal._evaluate(rig, targets, SETS, executor=ex)
    assert np.array_equal(got, serial)
    assert ex.submits == cal.TASKS_PER_WORKER * 2
    # one set: still spread over the workers, never more tasks than jobs
    ex = Counting(workers=8)
    one = cal._evaluate(rig, targets, SETS[1:2], executor=ex)
    assert np.array_equal(one, serial[1:2])
    assert ex.submits == 4  # the 4 distinct measurements of the set


def test_deal_shares_every_kind():
    jobs = [(s, n) for s in range(4) for n in range(3)]
    seen = []

    class Recorder:
        _max_workers = 2

        def submit(self, fn, parcel, sets, mine, threads):
            seen.append(mine)

            class Done:
                def result(self):
                    return [(s, n) for s, n in mine]
            return Done()

    values = cal._dispatch(Recorder(), None, [], [{}] * 4, jobs)
    assert values == jobs  # every job's value back in its place
    assert len(seen) == 4
    for mine in seen:  # 12 jobs of 3 kinds over 4 tasks: each task 3 jobs, 3 kinds
        assert sorted(n for _, n in mine) == [0, 1, 2]


def test_client_scatters_the_rig_once(rig, targets, serial):
    # one fit's evaluations share the scattered parcels (calibrate's cache)
    ex, shared = Counting(workers=2, client=True), {}
    a = cal._evaluate(rig, targets, SETS, executor=ex, scattered=shared)
    b = cal._evaluate(rig, targets, SETS[:1], executor=ex, scattered=shared)
    assert np.array_equal(a, serial) and np.array_equal(b, serial[:1])
    assert ex.scatters == 1  # the same rig and targets: the same scattered future
    cal._evaluate(rig, targets[:2], SETS[:1], executor=ex, scattered=shared)
    assert ex.scatters == 2  # other targets: sent again
    # the glide alternates the ring targets alone with all of them: each parcel is
    # sent once, not again at every switch
    cal._evaluate(rig, targets, SETS[:1], executor=ex, scattered=shared)
    cal._evaluate(rig, targets[:2], SETS[:1], executor=ex, scattered=shared)
    assert ex.scatters == 2


def test_scattered_parcels_do_not_outlive_the_fit(rig, targets):
    # a Dask future holds its client: a module-level cache of the last scattered future
    # kept every client (and its parcel on the cluster) alive after it was closed
    import gc
    import weakref

    class Client(Counting):
        def _scatter(self, data, broadcast=False, hash=True):
            fut = super()._scatter(data, broadcast=broadcast, hash=hash)
            fut.client = self  # as distributed.Future does
            return fut

    ex = Client(workers=1, client=True)
    cal._evaluate(rig, targets[:2], SETS[:1], executor=ex)
    ex._pool.shutdown()
    gone = weakref.ref(ex)
    del ex
    gc.collect()
    assert gone() is None


def test_parcel_round_trip(rig, targets):
    with pytest.raises(TypeError, match="mappingproxy"):
        pickle.dumps(rig)  # why the parcel exists
    back_rig, back_targets = pickle.loads(cal._parcel((rig, targets)))
    assert back_targets == targets
    assert dict(back_targets[3].params) == {"hold_target_s": 0.3}
    assert back_rig == rig
    with pytest.raises(TypeError):  # still read-only
        back_rig.channels["x"] = None


def _worker_state():
    import sys

    import dask

    return (dask.config.get("distributed.worker.profile.enabled"),
            dask.config.get("distributed.admin.tick.interval"),
            # the kernel compiled or loaded from numba's cache (importing does neither)
            bool("vibelab.drive._kernel" in sys.modules
                 and sys.modules["vibelab.drive._kernel"].run.signatures))


def test_dask_local_cluster_is_bit_identical(rig, targets, serial):
    pytest.importorskip("distributed")
    with simulation_executor(2, "local") as client:
        # the workers come up quiet (no profiler sampling the tasks, a 1 s health tick)
        # and warm (the simulator imported and its kernel loaded before the first task)
        states = client.run(_worker_state)
        assert len(states) == 2
        assert all(st == (False, "1s", True) for st in states.values()), states
        got = cal._evaluate(rig, targets, SETS, executor=client)
        again = cal._evaluate(rig, targets, SETS[2:], executor=client)
    assert np.array_equal(got, serial)
    assert np.array_equal(again, serial[2:])
