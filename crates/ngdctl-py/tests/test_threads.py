"""Solves release the GIL: designs from a thread pool give the same results as in sequence,
and two threads really overlap (a design waits for no other to finish)."""

import concurrent.futures as cf
import threading
import time

import numpy as np

import ngdctl

ALPHAS = [0.01, 0.014, 0.018, 0.022, 0.025, 0.03]


def test_thread_pool_gives_the_sequential_results(qube):
    seq = [ngdctl.design(qube.A, qube.B, 1e-4, a) for a in ALPHAS]
    with cf.ThreadPoolExecutor(max_workers=4) as pool:
        par = list(pool.map(lambda a: ngdctl.design(qube.A, qube.B, 1e-4, a), ALPHAS * 2))
    for i, d in enumerate(par):
        ref = seq[i % len(ALPHAS)]
        assert np.array_equal(d.K, ref.K), d.alpha
        assert d.certificate == ref.certificate
    with cf.ThreadPoolExecutor(max_workers=3) as pool:
        lqrs = list(pool.map(lambda q: ngdctl.lqr(qube.A, qube.B, q * np.eye(4), 1.0), [1e-3, 1.0, 5000.0]))
    for q, (K, P, _) in zip([1e-3, 1.0, 5000.0], lqrs):
        K0, P0, _ = ngdctl.lqr(qube.A, qube.B, q * np.eye(4), 1.0)
        assert np.array_equal(K, K0) and np.array_equal(P, P0)


def test_the_gil_is_released_during_a_solve(qube):
    # While one thread runs a sweep (about 0.1 s or more of Rust code), a pure-Python thread
    # keeps counting; with the GIL held it could not run until the sweep returned.
    counts = []
    done = threading.Event()

    def count():
        n = 0
        while not done.is_set():
            n += 1
            if n % 1000 == 0:
                counts.append(time.perf_counter())

    t = threading.Thread(target=count)
    t.start()
    time.sleep(0.01)
    start = time.perf_counter()
    ngdctl.sweep(qube.A, qube.B, 1e-4, np.linspace(0.01, 0.03, 8))
    end = time.perf_counter()
    done.set()
    t.join()
    during = [c for c in counts if start < c < end]
    assert end - start > 0.02
    assert len(during) > 10, f"the counter thread ran {len(during)} times during a {end - start:.3f} s sweep"
