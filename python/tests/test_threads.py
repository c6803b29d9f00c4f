"""Transfers from several Python threads at once: the GIL is released while the library works."""
import threading

import numpy as np
import pytest

import libblend


@pytest.fixture(scope="module")
def case():
    patch = libblend.generate("bump", count=3, patch={"resolution": 97})
    base = libblend.generate("cylinder", radius=1.5, height=3.0, n_around=160, n_along=80)
    placed = libblend.place_patch(patch.mesh, [1.5, 0, 1.5], [1, 0, 0], size=1.0, lift=0.01)
    return placed, base


def test_two_threads_give_the_results_of_one(case):
    patch, base = case
    alone = libblend.transfer(patch, base, num_threads=1)
    results, errors = [None, None], []

    def run(k):
        try:
            results[k] = libblend.transfer(patch, base, num_threads=1)
        except Exception as e:  # reported below
            errors.append(e)

    threads = [threading.Thread(target=run, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    for r in results:
        assert np.array_equal(r.blended.V, alone.blended.V)


def test_python_runs_while_a_transfer_works(case):
    """With the GIL held for the whole call the main thread would not run at
    all until it returned; released, it keeps counting meanwhile."""
    patch, base = case
    done = threading.Event()
    lines = []

    def run():
        libblend.transfer(patch, base, num_threads=1, progress=lines.append)
        done.set()

    t = threading.Thread(target=run)
    t.start()
    ticks_while_running = 0
    while not done.is_set():
        ticks_while_running += 1
        done.wait(0.001)
    t.join()
    assert ticks_while_running > 20
    assert any(line.startswith("reconstruct") for line in lines)  # the callback ran in the thread
