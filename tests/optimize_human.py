"""The 3R human as the optimisation tests see it: signals from Newton–Euler (not a test file).

Signals of the study's three-link human (thesis Table 3.1) on symbols, so that the
subject's numbers are NLP parameters:

* ``tau`` (3,): ankle, knee, hip torques, N·m (``rnea`` on ``symbolic_copy(chain)``);
* ``grf`` (2,): ground reaction on the feet, N = the ankle reaction ``forces[0]`` plus the
  feet's weight (feet at rest, pinned at the ankle);
* ``com`` (2,): whole-body (chain) centre of mass, m;
* ``ground_moment`` (1,): the ground's moment on the feet about the ankle, N·m (feet
  centre of mass taken at the ankle, ankle on the floor): the centre of pressure is
  ``ground_moment / grf_y``.

Parameters ``p = [parameter_vector(chain), feet_mass]``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from sitstand.body.human import Subject, human_chain, three_link_body
from sitstand.dynamics.newton_euler import rnea
from sitstand.mechanism.chain import parameter_vector, symbolic_copy
from sitstand.mechanism.kinematics import centre_of_mass
from sitstand.optimize.problem import Duration, Problem
from sitstand.trajectory.bspline import BoundaryConditions

DEG = np.pi / 180
NAMES = ("ankle", "knee", "hip")
# Thesis Table 3.2; the trunk's initial rate read as rad/s (see the brief).
STUDY_BOUNDARY = BoundaryConditions(
    q_start=np.array([63.0, 110.0, -113.0]) * DEG,
    q_end=np.array([90.0, 0.0, 0.0]) * DEG,
    qd_start=np.array([0.0, 0.0, -0.85]),
    qd_end=np.zeros(3),
)
# Human-like joint ranges for the "bounded" problem (rad).
LOWER = np.array([40.0, -5.0, -150.0]) * DEG
UPPER = np.array([120.0, 140.0, 20.0]) * DEG


def human_signals(subject: Subject | None = None) -> tuple[ca.Function, np.ndarray]:
    """(signals function, its parameter values) of a subject's 3R chain."""
    body = three_link_body(subject or Subject())
    chain = human_chain(body)
    chain_sym, p = symbolic_copy(chain)
    feet_mass = ca.SX.sym("feet_mass")
    q, qd, qdd = (ca.SX.sym(k, 3) for k in ("q", "qd", "qdd"))
    result = rnea(chain_sym, q, qd, qdd)
    g = ca.vertcat(*[chain_sym.gravity[k] for k in range(3)])
    grf = result.forces[0][:2] - feet_mass * g[:2]
    com = centre_of_mass(chain_sym, q)[:2]
    moment = result.moments[0][2]
    function = ca.Function(
        "human_signals",
        [q, qd, qdd, ca.vertcat(p, feet_mass)],
        [result.tau, grf, com, moment],
        ["q", "qd", "qdd", "p"],
        ["tau", "grf", "com", "ground_moment"],
    )
    values = np.concatenate([parameter_vector(chain), [body.feet_mass_kg]])
    return function, values


def study_problem(bounded: bool = False, **changes) -> Problem:
    """The unaided study problem: T = 2 s, 8 segments, 100 samples, dynamic effort."""
    function, values = human_signals()
    options = dict(
        signals=function, boundary=STUDY_BOUNDARY, segments=8, samples=100,
        duration=Duration(2.0), criteria="dynamic_effort", parameters=values, names=NAMES,
        fixed_parameters=structural_parameters(),
    )
    if bounded:
        options.update(lower=LOWER, upper=UPPER)
    options.update(changes)
    return Problem(**options)


def structural_parameters(n_joints: int = 3) -> np.ndarray:
    """Mask of the chain parameters that are structural for a planar chain (zeros here).

    Per joint ``alpha, d, theta`` (the chain is planar, about parallel z axes), the
    centre of mass's y and z, the products of inertia; gravity's x and z; the end frame's
    ``alpha, d, theta``. Lengths, masses, com_x, the principal inertias and g_y stay
    parameters, so a new subject re-solves without rebuilding. The feet mass (last) too.
    """
    from sitstand.mechanism.chain import PARAMETERS_PER_JOINT

    mask = np.zeros(PARAMETERS_PER_JOINT * n_joints + 3 + 4 + 1, dtype=bool)
    for i in range(n_joints):
        k = PARAMETERS_PER_JOINT * i
        mask[[k + 0, k + 2, k + 3, k + 6, k + 7, k + 11, k + 12, k + 13]] = True
    k = PARAMETERS_PER_JOINT * n_joints
    mask[[k, k + 2, k + 3, k + 5, k + 6]] = True
    return mask
