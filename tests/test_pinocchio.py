"""An external library, built its own way from the same DH rows, returns the same torques."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from random_chains import chains, random_chain

from sitstand.body.human import Subject, human_chain, three_link_body
from sitstand.dynamics.compiled import InverseDynamics
from sitstand.mechanism.chain import Chain


def pinocchio_model(chain: Chain) -> pin.Model:
    """Each DH row becomes a joint placement Rot_x(alpha) Trans_x(a) Rot_z(theta) Trans_z(d),
    followed by Pinocchio's own RZ or PZ joint; links are attached with pin.Inertia."""
    model = pin.Model()
    parent = 0
    for joint in chain.joints:
        rx = pin.utils.rotate("x", joint.alpha)
        rz = pin.utils.rotate("z", joint.theta)
        placement = (
            pin.SE3(rx, np.zeros(3))
            * pin.SE3(np.eye(3), np.array([joint.a, 0.0, 0.0]))
            * pin.SE3(rz, np.zeros(3))
            * pin.SE3(np.eye(3), np.array([0.0, 0.0, joint.d]))
        )
        kind = pin.JointModelRZ() if joint.is_revolute else pin.JointModelPZ()
        parent = model.addJoint(parent, kind, placement, joint.name)
        inertia = pin.Inertia(
            float(joint.link.mass), np.asarray(joint.link.com), np.asarray(joint.link.inertia)
        )
        model.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
    model.gravity = pin.Motion(np.asarray(chain.gravity, dtype=float), np.zeros(3))
    return model


@settings(max_examples=30, deadline=None)
@given(chains)
def test_rnea_matches_pinocchio_on_random_chains(chain: Chain) -> None:
    model = pinocchio_model(chain)
    data = model.createData()
    rng = np.random.default_rng(abs(hash(chain.name)) % 2**32)
    N = 5
    Q, QD, QDD = (rng.uniform(-2, 2, (N, chain.n)) for _ in range(3))
    ours, forces, _ = InverseDynamics.build(chain, jit=False)(Q, QD, QDD)
    for k in range(N):
        theirs = pin.rnea(model, data, Q[k], QD[k], QDD[k])
        assert np.allclose(ours[k], theirs, atol=1e-9, rtol=0)
        # The reaction at the first joint: Pinocchio's joint force f[1] is the spatial
        # force transmitted to joint 1's subtree, in joint 1's frame.
        pin.forwardKinematics(model, data, Q[k])
        f1 = data.f[1].linear
        R1 = data.oMi[1].rotation
        assert np.allclose(forces[k, 0], R1 @ f1, atol=1e-9)


def test_human_chain_matches_pinocchio() -> None:
    chain = human_chain(three_link_body(Subject(mass_kg=82.0, height_m=1.83, sex="male")))
    model = pinocchio_model(chain)
    data = model.createData()
    q = np.radians([63.0, 110.0, -113.0])
    qd = np.array([0.2, -1.0, 0.8])
    qdd = np.array([1.0, -3.0, 2.0])
    ours, _, _ = InverseDynamics.build(chain, jit=False)(q, qd, qdd)
    assert ours[0] == pytest.approx(pin.rnea(model, data, q, qd, qdd), abs=1e-9)


def test_random_chain_is_not_trivially_planar() -> None:
    """The property test really exercises alpha != 0 and prismatic joints."""
    kinds = [j.type.value for s in range(40) for j in random_chain(s, 4).joints]
    alphas = [j.alpha for s in range(40) for j in random_chain(s, 4).joints]
    assert "prismatic" in kinds and "revolute" in kinds
    assert max(abs(a) for a in alphas) > 1.0
