"""Random modified-DH chains for property tests (revolute and prismatic, alpha != 0)."""

from __future__ import annotations

import casadi as ca
import numpy as np
from hypothesis import strategies as st

from sitstand.mechanism.chain import Chain, EndFrame, Joint, JointType, Link


def random_inertia(rng: np.random.Generator) -> np.ndarray:
    """A physical inertia tensor: principal moments obeying the triangle inequality."""
    a, b = rng.uniform(0.01, 0.5, size=2)
    c = rng.uniform(abs(a - b), a + b)
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return Q @ np.diag([a, b, c]) @ Q.T


def random_chain(seed: int, n: int, planar: bool = False) -> Chain:
    rng = np.random.default_rng(seed)
    joints = []
    for i in range(n):
        kind = JointType.PRISMATIC if rng.random() < 0.3 else JointType.REVOLUTE
        joints.append(
            Joint(
                name=f"j{i}",
                type=kind,
                alpha=0.0 if planar else float(rng.uniform(-np.pi, np.pi)),
                a=float(rng.uniform(-0.5, 0.5)),
                d=0.0 if planar else float(rng.uniform(-0.5, 0.5)),
                theta=float(rng.uniform(-np.pi, np.pi)),
                link=Link(
                    float(rng.uniform(0.1, 5.0)), rng.uniform(-0.3, 0.3, 3), random_inertia(rng)
                ),
            )
        )
    end = EndFrame(a=float(rng.uniform(0.1, 0.5)))
    return Chain(name=f"random-{seed}", joints=tuple(joints), end=end)


chains = st.builds(random_chain, st.integers(0, 2**31 - 1), st.integers(1, 6))


def state(seed: int, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed + 1)
    return tuple(rng.uniform(-2, 2, n) for _ in range(3))  # type: ignore[return-value]


def symbols(n: int) -> tuple[ca.SX, ca.SX, ca.SX]:
    return ca.SX.sym("q", n), ca.SX.sym("qd", n), ca.SX.sym("qdd", n)
