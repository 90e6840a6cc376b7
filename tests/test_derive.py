"""Closed form: SymPy Lagrangian M, C, G equal SymPy Newton-Euler identically; the CLI."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import sympy as sp
from click.testing import CliRunner

from sitstand.body.human import Subject, human_chain, three_link_body
from sitstand.cli import cli
from sitstand.dynamics.lagrange import lagrangian_terms
from sitstand.dynamics.symbolic import derive, newton_euler
from sitstand.mechanism.human_device import fourbar_loop

CHAINS = {"human-3r": human_chain(three_link_body(Subject())), "fourbar": fourbar_loop().chain}


def _trig_polynomial_is_zero(expr: sp.Expr, q: sp.Matrix) -> bool:
    """expr == 0 as an identity: expand the trig of sums, then reduce by s² + c² = 1."""
    n = len(q)
    S, Cs = sp.symbols(f"S1:{n + 1}"), sp.symbols(f"C1:{n + 1}")
    e = sp.expand(sp.expand_trig(sp.expand(expr)))
    e = e.subs({sp.sin(q[i]): S[i] for i in range(n)} | {sp.cos(q[i]): Cs[i] for i in range(n)})
    e = sp.expand(e)
    _, remainder = sp.reduced(e, [S[i] ** 2 + Cs[i] ** 2 - 1 for i in range(n)], *S, *Cs)
    return sp.expand(remainder) == 0


@pytest.mark.parametrize("name", list(CHAINS))
def test_lagrange_closed_form_equals_newton_euler_symbolically(name: str) -> None:
    dyn = derive(CHAINS[name])
    sc = dyn.sc
    difference = dyn.M * sc.qdd + dyn.C * sc.qd + dyn.G - newton_euler(sc)
    assert all(_trig_polynomial_is_zero(e, sc.q) for e in difference)
    # and the identity check can fail: a wrong sign in one term is caught
    assert not _trig_polynomial_is_zero(difference[0] + sc.qdd[0] * dyn.M[0, 1] * 1e-3, sc.q)


@pytest.mark.parametrize("name", list(CHAINS))
def test_closed_form_matches_the_casadi_lagrangian_numerically(name: str) -> None:
    chain = CHAINS[name]
    dyn = derive(chain)
    sc = dyn.sc
    rng = np.random.default_rng(3)
    qv, qdv = rng.uniform(-2, 2, chain.n), rng.uniform(-2, 2, chain.n)
    subs = dict(sc.values) | dict(zip(sc.q, qv)) | dict(zip(sc.qd, qdv))
    M = np.array(dyn.M.subs(subs).evalf(), dtype=float)
    C = np.array(dyn.C.subs(subs).evalf(), dtype=float)
    G = np.array(dyn.G.subs(subs).evalf(), dtype=float).ravel()
    q, qd = ca.SX.sym("q", chain.n), ca.SX.sym("qd", chain.n)
    t = lagrangian_terms(chain, q, qd)
    Mc, Cc, Gc = (np.asarray(x) for x in ca.Function("f", [q, qd], [t.M, t.C, t.G])(qv, qdv))
    assert np.allclose(M, Mc, atol=1e-12) and np.allclose(C, Cc, atol=1e-12)
    assert np.allclose(G, Gc.ravel(), atol=1e-10)


def test_derive_command_text_and_latex() -> None:
    runner = CliRunner()
    out = runner.invoke(cli, ["derive", "--model", "human-3r"])
    assert out.exit_code == 0, out.output
    assert "M[1,1] = " in out.output and "cos(q2 + q3)" in out.output and "G[3] = " in out.output
    assert "parameters: " in out.output and "g = 9.81" in out.output
    out = runner.invoke(cli, ["derive", "--model", "fourbar", "--latex"])
    assert out.exit_code == 0, out.output
    assert "\\left[" in out.output and "loops cut open" in out.output
