"""The robot's sweeps release the GIL: Python threads keep running while one computes."""
import json  # noqa: F401 - imported here, not inside a sweep's result conversion (below)
import threading

import numpy  # noqa: F401
import pytest

from nfoc import twr

# Each sweep on one worker thread, sized to take about half a second of CPU here (several
# hundred ticks below), so that a released GIL is plain even on a loaded machine.
SWEEPS = {
    "range": lambda s: twr.range(s, dt=2.5e-4, threads=1),
    "basin": lambda s: twr.basin(s, pitch=(-60.0, 60.0, 13), pitch_rate=(-200.0, 200.0, 13),
                                 duration=10.0, threads=1),
    "montecarlo": lambda s: twr.montecarlo(s, runs=128, search=False, threads=1),
}

# The main thread ticks once per 1 ms wait, and each tick needs the GIL back. A sweep holding
# the GIL would allow at most a few ticks however long it ran: one or two before it enters C++
# (more only if the OS stops the worker just then) and one after it returns, before it sets
# `done`. Released, the ticks follow the sweep's length: some hundreds on an idle machine, and
# under load the sweep slows with the ticks (both compete for the same cores), so the count
# stays well above the bound. The bound is counted in GIL hand-backs, not in time. json and
# numpy are imported up front: a first import inside the worker (the dict and the arrays are
# built from them) runs Python code that hands the GIL round and would tick regardless.
MIN_TICKS = 20


@pytest.mark.parametrize("name", sorted(SWEEPS))
def test_sweep_lets_the_main_thread_run(name):
    done = threading.Event()
    out = {}

    def work():
        try:
            out["result"] = SWEEPS[name](twr.Scenario("loc"))
        except BaseException as e:  # noqa: BLE001 - re-raised in the main thread
            out["error"] = e
        finally:
            done.set()

    worker = threading.Thread(target=work)
    ticks = 0
    worker.start()
    while not done.wait(0.001):
        ticks += 1
    worker.join()
    if "error" in out:
        raise out["error"]
    assert out["result"]["runs" if name != "basin" else "cells"] > 0
    assert ticks >= MIN_TICKS, f"{name}: the main thread ran {ticks} times during the sweep"
