"""RBF-SMC: the task SMC with Kp, Ki tuned through an RBF identification network (eqs. 5.12-5.22).

Per axis six Gaussian nodes on x~ = [Du~, X_a~] (controllers/tuned_smc.py):

    h_j = exp(-||x~ - c_j||^2 / (2 b_j^2))      (eq. 5.12 with 2 b^2, DESIGN.md section 13)
    X_f~ = sum_j w_j h_j                         (eq. 5.13)

trained by eqs. 5.15-5.16 (gradients by AD) with the Jacobian of eq. 5.17 as dX_f~/dDu~.
Initial values as section 5.6.3: weights 1, widths 1, mu = eta = 0.2, alpha = 0.05. The
thesis' equal centres (1.5) would keep the six nodes identical forever (every node sees the
same gradient); the centres are therefore spread evenly over [-1.5, 1.5] on both inputs
(node j at c_j = (-1.5 + 0.6 (j - 1)) [1, 1]), deterministic and inside the normalised range
of the chapter-5 motion. Widths are kept >= 0.1 so that h stays smooth.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from controllers.tuned_smc import (
    BUILD_OPTIONS,  # noqa: F401 - registry.build_options reads it
    Identifier,
    make_tuned_smc,
)

N_NODES = 6
CENTRES = np.linspace(-1.5, 1.5, N_NODES)
WIDTH0 = 1.0
WIDTH_MIN = 0.1


def rbf_predict(x: ca.SX, theta: ca.SX) -> ca.SX:
    """theta = [w (6), b (6), c_1 (6), c_2 (6)]: sum_j w_j exp(-||x - c_j||^2 / (2 b_j^2))."""
    w, b = theta[0:N_NODES], theta[N_NODES : 2 * N_NODES]
    c1, c2 = theta[2 * N_NODES : 3 * N_NODES], theta[3 * N_NODES : 4 * N_NODES]
    r2 = (x[0] - c1) ** 2 + (x[1] - c2) ** 2
    return ca.dot(w, ca.exp(-r2 / (2.0 * b**2)))


def _floor_widths(theta: ca.SX) -> ca.SX:
    b = ca.fmax(theta[N_NODES : 2 * N_NODES], WIDTH_MIN)
    return ca.vertcat(theta[:N_NODES], b, theta[2 * N_NODES :])


def rbf_identifier() -> Identifier:
    theta0 = np.concatenate([np.ones(N_NODES), np.full(N_NODES, WIDTH0), CENTRES, CENTRES])
    return Identifier("rbf", tuple(theta0), rbf_predict, _floor_widths)


def make_rbf_smc(dyn=None, hold_pose=None, **overrides):
    """RBF-SMC as a StepFunction (see controllers/tuned_smc.py for ports and parameters)."""
    return make_tuned_smc(
        rbf_identifier(),
        "rbf_smc",
        "task-space SMC with RBF-network auto-tuned Kp, Ki (eqs. 5.4-5.22)",
        dyn,
        hold_pose,
        **overrides,
    )
