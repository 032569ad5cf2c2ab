"""Plants written in Python against the same plant in C++ (examples/cart_pendulum.hpp)."""
import math

import numpy as np
import pytest

import nfoc
from nfoc._nfoc import _testing


class Pendulum(nfoc.SdcPlant):
    """examples/cart_pendulum.hpp line for line, in the same order of operations."""

    M, m, l, g = 1.0, 0.3, 0.5, 9.81

    def __init__(self):
        super().__init__(4, 1)

    def factorise(self, x):
        M, m, l, g = self.M, self.m, self.l, self.g
        s, c = math.sin(x[2]), math.cos(x[2])
        d = M + m * s * s
        sinc = 1.0 if x[2] == 0.0 else s / x[2]
        A = np.zeros((4, 4))
        A[0, 1] = A[2, 3] = 1.0
        A[1, 2] = -m * g * c * sinc / d
        A[1, 3] = m * l * x[3] * s / d
        A[3, 2] = (M + m) * g * sinc / (l * d)
        A[3, 3] = -m * x[3] * s * c / d
        B = np.array([[0.0], [1.0 / d], [0.0], [-c / (l * d)]])
        return A, B

    def dynamics(self, x, u):
        M, m, l, g = self.M, self.m, self.l, self.g
        s, c = math.sin(x[2]), math.cos(x[2])
        d, w2 = M + m * s * s, x[3] * x[3]
        return np.array([x[1], (u[0] + m * s * (l * w2 - g * c)) / d, x[3],
                         (-u[0] * c - m * l * w2 * s * c + (M + m) * g * s) / (l * d)])


Q = np.diag([1.0, 1.0, 10.0, 1.0])
R = np.array([[0.01]])
X0 = np.array([0.0, 0.0, math.radians(40.0), 0.0])


def run(plant, **kwargs):
    return nfoc.simulate(plant, nfoc.NfocController(plant, Q, R), X0, dt=1e-3, duration=3.0,
                         **kwargs)


def test_python_pendulum_matches_cpp_step_for_step():
    py, cpp = run(Pendulum()), run(_testing.CartPendulum())
    assert py.status == cpp.status == "completed"
    assert py.x.shape == cpp.x.shape == (4, 3001)
    # The same formulas through the same libm and the same solver: equal to rounding. 1e-12
    # relative to each state's scale allows a differently rounded intermediate, nothing more.
    scale = np.abs(cpp.x).max(axis=1, keepdims=True)
    assert np.abs(py.x - cpp.x).max() <= 1e-12 * scale.max()
    assert np.abs(py.u - cpp.u).max() <= 1e-12 * np.abs(cpp.u).max()
    assert abs(cpp.x[2, -1]) < 0.1 * X0[2]  # and the pole is nearly up again


def test_python_pendulum_under_saturation_matches_cpp():
    plants = [nfoc.twr.augment(p, 30.0) for p in (Pendulum(), _testing.CartPendulum())]
    runs = []
    for p in plants:
        Qc = np.diag([1.0, 1.0, 10.0, 1.0, 0.0])
        c = nfoc.NfocController(p, Qc, np.array([[1e-3]]),
                                schedule=nfoc.twr.saturation_schedule(p, 0.01))
        runs.append(nfoc.simulate(p, c, np.append(X0, 0.0), duration=2.0))
    assert runs[0].status == runs[1].status == "completed"
    np.testing.assert_allclose(runs[0].x, runs[1].x, rtol=0, atol=1e-12 * np.abs(runs[1].x).max())
    assert np.abs(runs[0].v).max() <= 30.0  # the force never exceeds the limit


def test_plant_from_callables_equals_subclass():
    p = Pendulum()
    q = nfoc.SdcPlant(4, 1, factorise=p.factorise, dynamics=p.dynamics)
    a, b = run(p), run(q)
    np.testing.assert_array_equal(a.x, b.x)


def test_plant_methods_callable_from_python():
    cpp = _testing.CartPendulum()
    A, B = cpp.factorise(X0)
    Ap, Bp = Pendulum().factorise(X0)
    np.testing.assert_allclose(A, Ap, rtol=1e-15, atol=0)
    np.testing.assert_allclose(B, Bp, rtol=1e-15, atol=0)
    np.testing.assert_allclose(cpp.dynamics(X0, [1.0]), Pendulum().dynamics(X0, [1.0]), rtol=1e-15)


def test_linear_controller_from_lqr():
    p = Pendulum()
    A, B = p.factorise(np.zeros(4))  # at the origin the SDC form is the linearisation
    K, _, E = nfoc.lqr(A, B, Q, R)
    assert np.all(E.real < 0)
    r = nfoc.simulate(p, nfoc.LinearController(K), [0, 0, math.radians(10), 0], duration=5)
    assert r.stable and r.x.shape[1] == 5001


def test_callback_returning_a_wrong_shape_names_it():
    bad = nfoc.SdcPlant(4, 1, factorise=lambda x: (np.zeros((3, 3)), np.zeros((4, 1))),
                        dynamics=Pendulum().dynamics)
    with pytest.raises(nfoc.InputError) as e:
        run(bad)
    assert e.value.field == "factorise: A" and "(4, 4)" in str(e.value)


def test_callback_exception_propagates():
    def boom(x):
        raise RuntimeError("boom")
    with pytest.raises(RuntimeError, match="boom"):
        run(nfoc.SdcPlant(4, 1, factorise=boom, dynamics=Pendulum().dynamics))


def test_missing_method_is_a_type_error():
    class Half(nfoc.SdcPlant):
        def __init__(self):
            super().__init__(4, 1)

        def dynamics(self, x, u):
            return np.zeros(4)
    with pytest.raises(TypeError, match="factorise"):
        run(Half())


def test_controller_of_the_wrong_size_is_refused():
    with pytest.raises(nfoc.InputError) as e:
        nfoc.simulate(Pendulum(), nfoc.LinearController(np.ones((1, 5))), X0)
    assert e.value.field == "controller"


def test_controller_keeps_its_plant_alive():
    c = nfoc.NfocController(Pendulum(), Q, R)  # the plant has no other reference
    u = c.compute(X0)
    assert u.shape == (1,) and np.isfinite(u).all()
