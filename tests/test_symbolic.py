"""Exact symbolic identities of the derivation (sympy)."""
import sympy as sp
import pytest

from flexexo.model import symbolic


@pytest.fixture(scope="module")
def d():
    return symbolic.derive()


def test_gravity_and_inertias_are_not_trivially_zero(d):
    # Guards the identities below against a model that degenerates (e.g. a
    # parameter symbol that sympy believes is zero).
    assert not symbolic.is_zero(d.G)
    for name in ("g", "I1", "I2", "m1", "m2", "lc1", "lc2"):
        sym = d.param(name)
        assert sym in (d.M.free_symbols | d.G.free_symbols), name


def test_point_mass_model_equals_printed_matrices(d):
    M_p, C_p, G_p = symbolic.paper_matrices(d)
    sub = symbolic.point_mass_substitution(d)
    assert symbolic.is_zero(d.M.subs(sub) - M_p)
    assert symbolic.is_zero(d.C.subs(sub) - C_p)
    assert symbolic.is_zero(d.G.subs(sub) - G_p)


def test_printed_matrices_differ_from_rigid_body(d):
    # The comparison above can fail: with link inertias the matrices differ.
    M_p, _, _ = symbolic.paper_matrices(d)
    assert not symbolic.is_zero(d.M - M_p)


def test_mass_matrix_symmetric(d):
    assert symbolic.is_zero(d.M - d.M.T)


def test_mdot_minus_2c_is_skew(d):
    Mdot = sp.Matrix(2, 2, lambda i, j: (sp.Matrix([d.M[i, j]]).jacobian(d.q) * d.dq)[0])
    N = Mdot - 2 * d.C
    assert symbolic.is_zero(N + N.T)


def test_energy_is_conserved_symbolically(d):
    zero = {**{w: 0 for w in d.w}, **{t: 0 for t in d.tau},
            d.param("B1"): 0, d.param("B2"): 0}
    dE = (sp.Matrix([d.energy]).jacobian(d.x) * d.f.subs(zero))[0]
    assert sp.simplify(dE) == 0


def test_energy_decreases_by_damping(d):
    zero = {**{w: 0 for w in d.w}, **{t: 0 for t in d.tau}}
    dE = (sp.Matrix([d.energy]).jacobian(d.x) * d.f.subs(zero))[0]
    B1, B2 = d.param("B1"), d.param("B2")
    expected = -B1 * d.dtheta[0] ** 2 - B2 * d.dtheta[1] ** 2
    assert sp.simplify(dE - expected) == 0


def test_fourth_derivative_gain(d):
    assert symbolic.is_zero(d.A - d.M.inv() * d.K * d.J.inv())
    for e in (*d.accel, *d.jerk, *d.b):
        assert e.free_symbols.isdisjoint(set(d.tau))


def test_state_transformation(d):
    st = symbolic.state_transformation(d)
    assert symbolic.is_zero(st.xdot2_residual)
    assert symbolic.is_zero(st.xdot4_residual)
    assert symbolic.is_zero(st.d1 - st.d1_printed)
    assert symbolic.is_zero(st.d2 - st.d2_printed_corrected)
    assert not symbolic.is_zero(st.d2 - st.d2_printed)


def test_explicit_law_gives_sdot_equal_um(d):
    ss = symbolic.sliding_surface(d)
    closed = ss.sdot.subs(dict(zip(d.tau, ss.tau_explicit)))
    assert symbolic.is_zero(closed - ss.u_m)


def test_eq9_is_implicit_and_solves_to_explicit_law(d):
    ss = symbolic.sliding_surface(d)
    assert not symbolic.is_zero(ss.eq9_residual.jacobian(d.tau))
    sol = sp.solve(list(ss.eq9_residual), list(d.tau), dict=True)
    assert len(sol) == 1
    assert symbolic.is_zero(sp.Matrix([sol[0][t] for t in d.tau]) - ss.tau_explicit)


@pytest.mark.parametrize("c, expected", [((50, 1, 1), False), ((1, 3, 3), True),
                                         ((6, 11, 6), True), ((1, -1, 3), False)])
def test_hurwitz_cubic(c, expected):
    import numpy as np
    assert symbolic.hurwitz_cubic(*c) is expected
    roots = np.roots([1.0, c[2], c[1], c[0]])
    assert bool(roots.real.max() < 0) is expected
