"""nfoc.care / lqr / ctrb against scipy and python-control's conventions.

Tolerances: both solvers are backward stable, so on these well-conditioned problems (Q >= I,
R >= I, entries O(1)) X agrees to a few hundred eps of its norm; 1e-9 relative leaves room for
the conditioning of random problems (cond up to ~1e4) without hiding a wrong answer, which
would differ at O(1).
"""
import numpy as np
import pytest
import scipy.linalg

import nfoc

RTOL = 1e-9


def random_problem(rng, n, m):
    A = rng.standard_normal((n, n))
    B = rng.standard_normal((n, m))  # generically controllable, hence stabilisable
    C = rng.standard_normal((n, n))
    Q = C.T @ C + np.eye(n)
    D = rng.standard_normal((m, m))
    R = D.T @ D + np.eye(m)
    return A, B, Q, R


def close(a, b, rtol=RTOL):
    return np.linalg.norm(a - b) <= rtol * max(1.0, np.linalg.norm(b))


def same_spectrum(a, b, rtol=1e-8):
    """Every eigenvalue of a has one of b within rtol of the spectrum's size, and back (sorting
    would pair the members of a conjugate pair by rounding noise in their real parts)."""
    tol = rtol * max(1.0, np.abs(b).max())
    return len(a) == len(b) and all(np.abs(b - z).min() <= tol for z in a) and \
        all(np.abs(a - z).min() <= tol for z in b)


@pytest.mark.parametrize("seed", range(12))
def test_care_matches_scipy(seed):
    rng = np.random.default_rng(seed)
    n, m = 2 + seed % 6, 1 + seed % 3
    A, B, Q, R = random_problem(rng, n, m)
    X, L, G = nfoc.care(A, B, Q, R)
    Xs = scipy.linalg.solve_continuous_are(A, B, Q, R)
    assert X.shape == (n, n) and G.shape == (m, n) and L.shape == (n,)
    assert close(X, Xs)
    assert close(G, np.linalg.solve(R, B.T @ Xs))
    assert np.all(L.real < 0)
    assert same_spectrum(L, np.linalg.eigvals(A - B @ G))


@pytest.mark.parametrize("seed", range(12))
def test_care_with_cross_term_and_descriptor_matches_scipy(seed):
    rng = np.random.default_rng(100 + seed)
    n, m = 2 + seed % 5, 1 + seed % 2
    A, B, Q, R = random_problem(rng, n, m)
    S = 0.2 * rng.standard_normal((n, m))  # small enough that Q - S R^-1 S' stays definite
    E = np.eye(n) + 0.2 * rng.standard_normal((n, n))
    X, L, G = nfoc.care(A, B, Q, R, S, E)
    # The equation itself, whatever scipy does: residual to a small multiple of eps.
    res = E.T @ X @ A + A.T @ X @ E - (E.T @ X @ B + S) @ G + Q
    assert np.linalg.norm(res) <= 1e-11 * (np.linalg.norm(Q) + np.linalg.norm(A.T @ X @ E))
    try:
        Xs = scipy.linalg.solve_continuous_are(A, B, Q, R, e=E, s=S)
    except np.linalg.LinAlgError:
        Xs = None  # scipy's pencil symmetry check refuses some of these (seen for seed 2)
    if Xs is not None:
        assert close(X, Xs)
        assert close(G, np.linalg.solve(R, B.T @ Xs @ E + S.T))
    # L: the generalised eigenvalues of (A - BG, E).
    Lg = scipy.linalg.eigvals(A - B @ G, E)
    assert same_spectrum(L, Lg)
    assert np.all(L.real < 0)


def test_care_defaults_and_slicot_method():
    rng = np.random.default_rng(5)
    A, B, Q, _ = random_problem(rng, 4, 2)
    X, _, _ = nfoc.care(A, B, Q)  # R = I
    assert close(X, scipy.linalg.solve_continuous_are(A, B, Q, np.eye(2)))
    Xs, _, _ = nfoc.care(A, B, Q, method="slicot")
    assert close(Xs, X)


def test_lqr_returns_gain_solution_eigenvalues():
    rng = np.random.default_rng(9)
    A, B, Q, R = random_problem(rng, 3, 1)
    K, S, E = nfoc.lqr(A, B, Q, R)
    X, L, G = nfoc.care(A, B, Q, R)
    np.testing.assert_array_equal(K, G)
    np.testing.assert_array_equal(S, X)
    np.testing.assert_array_equal(E, L)
    N = 0.1 * rng.standard_normal((3, 1))
    K, S, _ = nfoc.lqr(A, B, Q, R, N)
    assert close(S, scipy.linalg.solve_continuous_are(A, B, Q, R, s=N))


def test_ctrb():
    A = np.array([[0.0, 1.0], [-2.0, -3.0]])
    B = np.array([[0.0], [1.0]])
    np.testing.assert_array_equal(nfoc.ctrb(A, B), np.hstack([B, A @ B]))


def test_memory_orders_give_the_same_answer():
    rng = np.random.default_rng(3)
    A, B, Q, R = random_problem(rng, 5, 2)
    S = 0.1 * rng.standard_normal((5, 2))
    c = nfoc.care(A, B, Q, R, S)
    f = nfoc.care(*(np.asfortranarray(M) for M in (A, B, Q, R, S)))
    # A strided view (every other column of a wider array) reads the same entries.
    wide = np.zeros((5, 10))
    wide[:, ::2] = A
    v = nfoc.care(wide[:, ::2], B, Q, R, S)
    for a, b, w in zip(c, f, v):
        np.testing.assert_array_equal(a, b)  # the same numbers go in: the same bits come out
        np.testing.assert_array_equal(a, w)
    assert np.isfortran(A.T) and close(nfoc.care(A.T.T, B, Q, R)[0], nfoc.care(A, B, Q, R)[0], 0)


def test_non_square_A_names_A():
    with pytest.raises(nfoc.InputError) as e:
        nfoc.care(np.ones((2, 3)), np.ones((2, 1)), np.eye(2))
    assert e.value.field == "A"
    assert isinstance(e.value, ValueError)


@pytest.mark.parametrize("name", ["A", "B", "Q", "R", "S", "E"])
def test_non_finite_entry_names_its_argument(name):
    n, m = 3, 1
    args = dict(A=-np.eye(n), B=np.ones((n, m)), Q=np.eye(n), R=np.eye(m), S=np.zeros((n, m)),
                E=np.eye(n))
    args[name] = args[name].copy()
    args[name][0, 0] = np.nan
    with pytest.raises(nfoc.InputError) as e:
        nfoc.care(**args)
    assert e.value.field == name
    assert "nan" in str(e.value)


@pytest.mark.parametrize("R, why", [(np.array([[-1.0]]), "positive definite"),
                                     (np.zeros((1, 1)), "positive definite"),
                                     (np.ones((2, 2)), "must be (1, 1)")])
def test_bad_R_names_R(R, why):
    with pytest.raises(nfoc.InputError, match="^R: ") as e:
        nfoc.care(-np.eye(2), np.ones((2, 1)), np.eye(2), R)
    assert e.value.field == "R" and why in str(e.value)


def test_singular_R_is_refused_as_the_library_refuses_it():
    # [[2, 2], [2, 2]] passes a Cholesky factorisation by one rounding, but cannot be inverted.
    with pytest.raises(nfoc.InputError, match="^R: ") as e:
        nfoc.care(-np.eye(2), np.eye(2), np.eye(2), np.array([[2.0, 2.0], [2.0, 2.0]]))
    assert e.value.field == "R" and "singular" in str(e.value)


def test_wrong_B_and_1d_input_are_named():
    with pytest.raises(nfoc.InputError) as e:
        nfoc.care(np.eye(2), np.ones((3, 1)), np.eye(2))
    assert e.value.field == "B"
    with pytest.raises(nfoc.InputError) as e:
        nfoc.care(np.eye(2), np.ones(2), np.eye(2))  # 1-D B is ambiguous: refused
    assert e.value.field == "B" and "2-D" in str(e.value)


def test_unsolvable_problem_raises_riccati_error_with_status():
    # x1' = x1 is unstable and no input reaches it: not stabilisable.
    A = np.diag([1.0, -1.0])
    B = np.array([[0.0], [1.0]])
    with pytest.raises(nfoc.RiccatiError) as e:
        nfoc.care(A, B, np.eye(2))
    assert e.value.status == "not_stabilisable"
    assert "stabilisable" in e.value.message
    assert e.value.residual is None or e.value.residual >= 0


def test_imaginary_axis_eigenvalues_are_a_status():
    # A = 0, B = 0 in the second state, Q = 0 there: the Hamiltonian has eigenvalues at 0.
    A = np.zeros((2, 2))
    B = np.array([[1.0], [0.0]])
    with pytest.raises(nfoc.RiccatiError) as e:
        nfoc.care(A, B, np.diag([1.0, 0.0]))
    assert e.value.status in ("imaginary_axis_eigenvalues", "not_stabilisable")
