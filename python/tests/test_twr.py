"""nfoc.twr: the robot, its scenarios and sweeps, against the paper and the C++ results."""
import json
import math
import os
import subprocess

import numpy as np
import pytest

import nfoc
from nfoc import twr

# The paper prints K_l to three decimals: half a unit of the last digit.
PRINTED_TOL = 5e-4 + 1e-12


def test_lqr_gives_the_papers_K_l():
    A, B = twr.model(twr.parameters("ev3")).linearised()
    K, S, E = nfoc.lqr(A, B, np.diag(twr.Q_PAPER), np.diag(twr.R_PAPER))
    assert K.shape == (2, 5)
    for row in K:
        np.testing.assert_allclose(row, [-1.391, -1.449, -59.848, -7.168, -0.5], rtol=0,
                                   atol=PRINTED_TOL)
    assert np.all(E.real < 0)


def test_parameters_and_overrides():
    p = twr.parameters("ev3", M=0.7)
    assert p.M == 0.7 and p.L is None  # L derives from H
    assert p.resolve().L == pytest.approx(p.H / 2)
    with pytest.raises(nfoc.InputError) as e:
        twr.parameters("ev3", M=-1.0)
    assert e.value.field.endswith("M")
    with pytest.raises(nfoc.InputError) as e:
        twr.parameters("nope")
    assert e.value.field == "params"
    assert "nxtway-gs" in twr.preset_names()


def test_nfoc_from_60_deg_is_stable_and_matches_generic_simulate():
    r = twr.run(twr.Scenario("nfoc"), 60.0)
    assert r.stable and r.status == "completed", r.verdict
    assert r.x.shape == (5, 10001) and r.t[-1] == pytest.approx(10.0)
    assert r.metrics["peak_pitch_deg"] == pytest.approx(60.0)
    # The same run through the generic API: the same plant and controller, the same numbers.
    plant = twr.model("ev3")
    c = nfoc.NfocController(plant, np.diag(twr.Q_PAPER), np.diag(twr.R_PAPER))
    g = nfoc.simulate(plant, c, [0, 0, math.radians(60.0), 0, 0])
    np.testing.assert_array_equal(g.x, r.x)


def test_loc_well_beyond_its_range_is_not_stable():
    r = twr.run(twr.Scenario("loc"), 80.0)  # the paper's LOC range ends at 65.7 deg
    assert not r.stable and r.verdict


def test_paper_run_is_the_papers_setting():
    r = twr.paper_run("figure11_loc")  # LOC from 5 deg
    assert r.stable and r.metrics["peak_pitch_deg"] == pytest.approx(5.0)


def test_saturated_scenario_keeps_the_voltage_within_the_limit():
    r = twr.run(twr.Scenario("nfoc", saturation="ev3"), 20.0, duration=3.0)
    assert r.x.shape[0] == 6  # x6, the saturation's argument
    assert np.abs(r.v).max() <= 8.3 + 1e-9


def test_a_wound_up_run_says_whether_the_step_resolved_x6():
    # 48 V from 60 deg for 0.3 s (the windup peaks at 0.17 s): x6 changes by a dt of itself per
    # held step, a ~ 4e3 /s here, so 2.5e-4 s is far from resolving it and a quarter of the
    # step gets about a quarter of the change (measured 0.90 and 0.31; first order, with a's
    # peak moving a little, allows 0.2 to 0.45 of it).
    s = twr.Scenario("nfoc", saturation=48)
    coarse = twr.run(s, 60.0, dt=2.5e-4, duration=0.3).metrics
    fine = twr.run(s, 60.0, dt=6.25e-5, duration=0.3).metrics
    assert coarse["max_x6_step"] > 0.1
    assert 0.2 <= fine["max_x6_step"] / coarse["max_x6_step"] <= 0.45
    assert coarse["x6_step_reversals"] == 0
    assert "max_x6_step" not in twr.run(twr.Scenario("nfoc"), 10.0, duration=0.5).metrics
    # Held as a rate, x6 follows its exponential: the peak at 2.5e-4 s is within a decade of the
    # dt -> 0 limit (about 1e76.4; measured 1e77.18), where the held value's is 12 decades short.
    rate = twr.run(s, 60.0, dt=2.5e-4, duration=0.3, hold="rate").metrics
    assert abs(rate["log10_peak_abs_x6"] - 76.4) < 1.0
    assert coarse["log10_peak_abs_x6"] < 70.0
    with pytest.raises(nfoc.InputError) as e:
        twr.run(s, 60.0, dt=2.5e-4, duration=0.3, hold="gain")
    assert e.value.field == "hold"


def test_a_stopped_run_carries_its_fall_certificate():
    # Double precision only: the 48 V windup stops the run within milliseconds. From 125 deg
    # falling at 735 deg/s the robot is past saving there; from 60 deg at rest it is not.
    s = twr.Scenario("nfoc", saturation=48, precision="double")
    falling = twr.run(s, -125.0, -735.0, dt=1e-4, duration=1.0)
    assert not falling.stable
    cert = falling.metrics["fall_certificate"]
    assert cert["falls"] and 0.0 < cert["by_s"] <= 0.05
    assert falling.verdict.startswith("unstable: falls: ")
    upright = twr.run(s, 60.0, dt=1e-4, duration=1.0)
    assert not upright.metrics["fall_certificate"]["falls"]
    assert "fall not proved" in upright.verdict
    assert "fall_certificate" not in twr.run(twr.Scenario("nfoc"), 10.0, duration=0.5).metrics


def test_range_is_the_cli_shape_and_near_the_paper():
    # LOC is cheap: its whole range search at a coarse resolution.
    j = twr.range(twr.Scenario("loc"), resolution=0.5, scan_step=5.0)
    assert {"last_stable_deg", "first_unstable_deg", "failure_verdict", "runs", "scenario",
            "criterion", "dt", "resolution_deg", "duration_s", "converged_in_dt",
            "steps"} <= set(j)
    # The paper's 65.7 deg; at dt = 1 ms and 0.5 deg resolution within a few degrees.
    assert 60.0 < j["last_stable_deg"] < 70.0
    assert j["first_unstable_deg"] - j["last_stable_deg"] <= 0.5 + 1e-9
    # A given dt is one rung of the CLI's step ladder, the answer repeated in it.
    assert len(j["steps"]) == 1 and j["steps"][0]["dt"] == j["dt"] == 1e-3
    assert j["steps"][0]["last_stable_deg"] == j["last_stable_deg"]
    assert "precision" not in j  # LOC makes no Riccati updates to count


def test_range_with_a_hint_lands_on_the_scanned_answer_in_fewer_runs():
    scanned = twr.range(twr.Scenario("loc"), resolution=0.5, scan_step=5.0)
    hinted = twr.range(twr.Scenario("loc"), resolution=0.5, scan_step=5.0,
                       hint=scanned["last_stable_deg"] - 2.0)  # off by 2 deg: it widens
    assert hinted["last_stable_deg"] == scanned["last_stable_deg"]
    assert hinted["runs"] < scanned["runs"]
    with pytest.raises(ValueError, match="hint"):
        twr.range(twr.Scenario("loc"), hint=95.0)  # outside [lo, hi] = [0, 90]


def test_saturated_nfoc_range_reports_its_numerics():
    # Three runs (0, 5, 10 deg) of 1 s at 2 ms: each makes 501 updates (t = 0 included).
    j = twr.range(twr.Scenario("nfoc", saturation="ev3"), lo=0.0, hi=10.0, scan_step=5.0,
                  resolution=5.0, dt=2e-3, duration=1.0)
    assert j["runs"] == 3 and j["last_stable_deg"] == 10.0 and j["first_unstable_deg"] is None
    p = j["precision"]
    assert p["double"] + sum(p["multiprecision"].values()) == 3 * 501
    assert p["max_bits"] >= 53  # 53: every update certified in double
    # x6 is the saturation's argument [V]: it winds up from 0 as the controller pushes.
    assert 0.0 < j["peak_abs_x6"] < math.inf
    assert j["steps"][0]["precision"] == p


def _cli():
    """The nfoc CLI beside the build tree's module (build/nfoc), or None when installed."""
    exe = os.environ.get("NFOC_CLI") or os.path.join(
        os.path.dirname(os.path.abspath(nfoc.__file__)), "..", "..", "nfoc")
    return exe if os.path.isfile(exe) and os.access(exe, os.X_OK) else None


def _cli_json(*args):
    exe = _cli()
    if exe is None:
        pytest.skip("no nfoc CLI beside the module (installed package); NFOC_CLI names one")
    out = subprocess.run([exe, *args, "--json"], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def _cli_range_json(*args):
    # The CLI adds the executable's own version and commit ("build"), which the module's result,
    # from the library, does not carry; the rest is the same library JSON.
    out = _cli_json("range", *args)
    assert set(out.pop("build")) == {"version", "commit"}
    return out


def test_sweeps_give_the_clis_json_exactly():
    # The same library JSON behind both, so equal dicts (floats compared exactly: the same
    # runs on the same binary code; the results do not depend on the thread count).
    sat = twr.Scenario("nfoc", saturation="ev3")
    py = twr.range(sat, lo=0.0, hi=10.0, scan_step=5.0, resolution=5.0, dt=2e-3, duration=1.0)
    assert py == _cli_range_json("--controller", "nfoc", "--saturation", "ev3", "--lo", "0",
                                 "--hi", "10", "--scan-step", "5", "--resolution", "5", "--dt",
                                 "2e-3", "--duration", "1")
    # dt=None: the CLI's default, the search repeated at halved steps until it converges.
    py = twr.range(twr.Scenario("loc"), dt=None)
    assert len(py["steps"]) > 1
    assert py == _cli_range_json("--controller", "loc")
    py = twr.montecarlo(twr.Scenario("loc", saturation="ev3"), pitch_deg=20.0, runs=8,
                        search=False, duration=3.0)
    assert "peak_abs_x6" in py
    assert py == _cli_json("montecarlo", "--controller", "loc", "--saturation", "ev3", "--pitch",
                           "20", "--runs", "8", "--no-search", "--duration", "3")


def test_basin_summary_is_the_clis(tmp_path):
    py = twr.basin(twr.Scenario("loc", saturation="ev3"), pitch=(-40.0, 40.0, 5),
                   pitch_rate=(-100.0, 100.0, 3), duration=2.0)
    cli = _cli_json("basin", "--controller", "loc", "--saturation", "ev3", "--pitch-range",
                    "-40:40:5", "--pitch-rate-range", "-100:100:3", "--duration", "2", "--out",
                    str(tmp_path))
    # The CLI's own: its processes, wall time and files. The module's own: the maps.
    cli_only = {"processes", "threads_per_process", "wall_s", "csv", "figure_problem"}
    maps = {"pitch_deg", "pitch_rate_deg_s", "stable_map", "settle_time_s", "stop_time_s"}
    assert "peak_abs_x6" in cli
    assert {k: v for k, v in py.items() if k not in maps} == {
        k: v for k, v in cli.items() if k not in cli_only}


def test_basin_maps_and_thread_independence():
    kw = dict(pitch=(-60.0, 60.0, 5), pitch_rate=(-100.0, 100.0, 3), duration=2.0)
    one = twr.basin(twr.Scenario("loc"), threads=1, **kw)
    two = twr.basin(twr.Scenario("loc"), threads=2, **kw)
    assert one["stable_map"].shape == (3, 5) and one["cells"] == 15
    assert one["stable"] == int(one["stable_map"].sum())
    assert one["stable_map"][1, 2]  # upright and still is stable
    np.testing.assert_array_equal(one["stable_map"], two["stable_map"])
    np.testing.assert_array_equal(one["settle_time_s"], two["settle_time_s"])
    assert np.isnan(one["settle_time_s"][~one["stable_map"]]).all()


def test_montecarlo_is_the_cli_shape():
    j = twr.montecarlo(twr.Scenario("loc"), pitch_deg=20.0, runs=8, search=False, duration=3.0)
    assert j["runs"] == 8 and 0 <= j["successes"] <= 8
    assert 0.0 <= j["ci95"][0] <= j["success_rate"] <= j["ci95"][1] <= 1.0


def test_bad_scenario_input_names_the_field():
    with pytest.raises(nfoc.InputError) as e:
        twr.Scenario("pid")
    assert e.value.field == "controller"
    with pytest.raises(nfoc.InputError) as e:
        twr.Scenario("nfoc", saturation="lots")
    assert e.value.field == "saturation"
    with pytest.raises(nfoc.InputError) as e:
        twr.basin(twr.Scenario("loc"), pitch=(10.0, -10.0, 5))
    assert "pitch" in e.value.field
    with pytest.raises(nfoc.InputError) as e:
        twr.range(twr.Scenario("loc"), dt=None, min_dt=0.0)
    assert e.value.field == "min_dt"


def test_sdc_family_reaches_python():
    # Every SDC factorises the same f (the C++ suite checks 2000 states; here one, to 1e-12 of
    # the largest term); the pitch column's A(x) differs from the paper's away from upright.
    x = np.array([0.2, -1.0, 0.7, 3.0, 0.1])
    u = np.array([2.0, -1.0])
    paper, pitch = twr.TwrModel(twr.preset()), twr.TwrModel(twr.preset(), sdc="pitch")
    assert pitch.sdc == "pitch" and paper.sdc == "paper"
    (A1, B1), (A0, B0) = paper.factorise(x), pitch.factorise(x)
    f = paper.dynamics(x, u)
    for A, B in ((A1, B1), (A0, B0)):
        scale = (np.abs(A) @ np.abs(x) + np.abs(B) @ np.abs(u)).max()
        assert np.abs(A @ x + B @ u - f).max() <= 1e-12 * scale
    assert np.abs(A1 - A0).max() > 1e-3
    s = twr.Scenario("nfoc", sdc="alpha:0.5", q_schedule="1,-0.1")
    assert "SDC alpha:0.5" in s.describe() and "Q(x) 1,-0.1" in s.describe()
    with pytest.raises(nfoc.InputError) as e:
        twr.Scenario("nfoc", sdc="alpha:2")
    assert e.value.field == "sdc"
    with pytest.raises(nfoc.InputError) as e:
        twr.Scenario("loc", sdc="pitch")
    assert e.value.field == "sdc"
    with pytest.raises(nfoc.InputError) as e:
        twr.Scenario("nfoc", q_schedule="x")
    assert e.value.field == "q-schedule"
