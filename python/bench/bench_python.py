#!/usr/bin/env python3
"""Timings of nfoc from Python, each beside a same-run reference (BENCHMARKS.md, "Python").

    PYTHONPATH=build/python python3 python/bench/bench_python.py [--build build]

1. One nfoc.care on the robot's 5 x 5, m = 2 problem at x = 0 (Q = diag{20,1,1,1,5}, R = 10 I),
   end to end from Python, against scipy.linalg.solve_continuous_are on the same arrays and
   against the C++ solve alone (bench_care's BM_CareRobot/method:0/x3_deg:0/refine:1).
2. A 10 s NFOC run of the robot from 60 deg at dt = 1 ms from Python (nfoc.twr.run and
   nfoc.simulate), against bench_nfoc's BM_Run10sNfoc/dt_exp:3/warm:1.
3. The cart pendulum defined in Python against the same plant in C++, NFOC and LQR: the
   per-step cost of the Python callbacks (RK4: four dynamics calls a step, NFOC one factorise).
Medians of repeated timings, in CPU time of this process (time.process_time; the runs are
single-threaded) so that other jobs on a shared machine count less; the C++ figures are Google
Benchmark medians of 5 repetitions, CPU time likewise.
"""
import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time
import timeit

import numpy as np
import scipy.linalg

import nfoc
from nfoc import twr
from nfoc._nfoc import _testing

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))
from test_plant import Pendulum  # noqa: E402


def per_call(stmt, number, repeat=7):
    return statistics.median(timeit.repeat(stmt, number=number, repeat=repeat,
                                           timer=time.process_time)) / number


def median_time(f, repeat=5):
    times = []
    for _ in range(repeat):
        t0 = time.process_time()
        f()
        times.append(time.process_time() - t0)
    return statistics.median(times)


def cpp_median(binary, name):
    """Google Benchmark median of 5 repetitions, in seconds (None without the binary)."""
    if not os.path.exists(binary):
        return None
    out = subprocess.run([binary, f"--benchmark_filter=^{name}$", "--benchmark_repetitions=5",
                          "--benchmark_report_aggregates_only=true", "--benchmark_format=json"],
                         check=True, capture_output=True, text=True).stdout
    for b in json.loads(out)["benchmarks"]:
        if b.get("aggregate_name") == "median":
            scale = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}[b["time_unit"]]
            return b["cpu_time"] * scale
    return None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default="build")
    a = ap.parse_args()
    us, ms = 1e6, 1e3

    A, B = twr.model("ev3").factorise(np.zeros(5))
    Q, R = np.diag(twr.Q_PAPER), np.diag(twr.R_PAPER)
    t_nfoc = per_call(lambda: nfoc.care(A, B, Q, R), 2000)
    t_scipy = per_call(lambda: scipy.linalg.solve_continuous_are(A, B, Q, R), 200)
    t_cpp = cpp_median(os.path.join(a.build, "bench", "bench_care"),
                       "BM_CareRobot/method:0/x3_deg:0/refine:1")
    print("1. care, robot 5 x 5, m = 2")
    print(f"   nfoc.care from Python        {t_nfoc * us:8.1f} us")
    print(f"   scipy solve_continuous_are   {t_scipy * us:8.1f} us   (nfoc {t_scipy / t_nfoc:.1f}x faster)")
    if t_cpp:
        print(f"   C++ SolveCare (bench_care)   {t_cpp * us:8.1f} us   (Python adds {(t_nfoc - t_cpp) * us:.1f} us)")

    scenario = twr.Scenario("nfoc")
    t_run = median_time(lambda: twr.run(scenario, 60.0))
    plant = twr.model("ev3")
    x0 = [0, 0, math.radians(60.0), 0, 0]

    def generic():
        nfoc.simulate(plant, nfoc.NfocController(plant, Q, R), x0)
    t_generic = median_time(generic)
    t_cpp_run = cpp_median(os.path.join(a.build, "bench", "bench_nfoc"),
                           "BM_Run10sNfoc/dt_exp:3/warm:1")
    print("2. 10 s NFOC run of the robot from 60 deg, dt = 1 ms")
    print(f"   nfoc.twr.run                 {t_run * ms:8.2f} ms")
    print(f"   nfoc.simulate(model, Nfoc..) {t_generic * ms:8.2f} ms")
    if t_cpp_run:
        print(f"   C++ RunTwr (bench_nfoc)      {t_cpp_run * ms:8.2f} ms   "
              f"(ratios {t_run / t_cpp_run:.3f}, {t_generic / t_cpp_run:.3f})")

    print("3. cart pendulum, 2 s at dt = 1 ms (2000 RK4 steps)")
    Qp, Rp = np.diag([1.0, 1.0, 10.0, 1.0]), np.array([[0.01]])
    xp = [0, 0, math.radians(40.0), 0]
    K, _, _ = nfoc.lqr(*Pendulum().factorise(np.zeros(4)), Qp, Rp)
    for label, make in (("NFOC", lambda p: nfoc.NfocController(p, Qp, Rp)),
                        ("LQR ", lambda p: nfoc.LinearController(K))):
        t = {}
        for kind, p in (("python", Pendulum()), ("c++", _testing.CartPendulum())):
            t[kind] = median_time(lambda: nfoc.simulate(p, make(p), xp, duration=2.0))
        calls = 5 if label == "NFOC" else 4
        step = (t["python"] - t["c++"]) / 2000
        print(f"   {label} python plant {t['python'] * ms:7.1f} ms, C++ plant {t['c++'] * ms:6.2f} ms:"
              f" callbacks {step * us:5.1f} us a step ({calls} calls, {step / calls * us:.1f} us each)")

    # The bindings' own share: callbacks that only return arrays made beforehand, under a fixed
    # gain (four dynamics calls a step, no numpy work in them).
    xdot = np.zeros(4)
    trivial = nfoc.SdcPlant(4, 1, factorise=None, dynamics=lambda x, u: xdot)
    t_trivial = median_time(lambda: nfoc.simulate(trivial, nfoc.LinearController(K), xp,
                                                  duration=2.0))
    t_cpp = median_time(lambda: nfoc.simulate(_testing.CartPendulum(), nfoc.LinearController(K),
                                              xp, duration=2.0))
    call = (t_trivial - t_cpp) / (4 * 2000)
    print(f"   binding overhead alone: {call * us:.2f} us a callback (a callback that returns a "
          f"ready array)")


if __name__ == "__main__":
    main()
