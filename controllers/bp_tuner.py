"""BP-SMC: the task SMC with Kp, Ki tuned through a back-propagation network (section 5.6.3).

Per axis a two-layer network in the RBF's role (controllers/tuned_smc.py): six sigmoid hidden
nodes with the thesis' threshold 0.6 and a linear output,

    X_f~ = sum_j v_j sig(W_j . x~ - 0.6),   sig(z) = 1 / (1 + exp(-z)),

trained by back-propagation (the momentum gradient rule of eq. 5.15, derivatives by AD), its
input derivative the Jacobian estimate. Weights start at 1 (section 5.6.3), learning rates
0.2. Identical hidden weights would stay identical forever, so the input weights are spread
deterministically: W_j = [1 + 0.2 d_j, 1 - 0.2 d_j], d_j evenly over [-1, 1].
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from controllers.tuned_smc import (
    BUILD_OPTIONS,  # noqa: F401 - registry.build_options reads it
    Identifier,
    make_tuned_smc,
)

N_HIDDEN = 6
THRESHOLD = 0.6
SPREAD = 0.2 * np.linspace(-1.0, 1.0, N_HIDDEN)


def sigmoid(z):
    return 1.0 / (1.0 + ca.exp(-z))


def bp_predict(x: ca.SX, theta: ca.SX) -> ca.SX:
    """theta = [W_1 (6), W_2 (6), v (6)]: sum_j v_j sig(W_1j x_1 + W_2j x_2 - 0.6)."""
    w1, w2, v = theta[0:N_HIDDEN], theta[N_HIDDEN : 2 * N_HIDDEN], theta[2 * N_HIDDEN :]
    return ca.dot(v, sigmoid(w1 * x[0] + w2 * x[1] - THRESHOLD))


def bp_identifier() -> Identifier:
    theta0 = np.concatenate([1.0 + SPREAD, 1.0 - SPREAD, np.ones(N_HIDDEN)])
    return Identifier("bp", tuple(theta0), bp_predict)


def make_bp_smc(dyn=None, hold_pose=None, **overrides):
    """BP-SMC as a StepFunction (see controllers/tuned_smc.py for ports and parameters)."""
    return make_tuned_smc(
        bp_identifier(),
        "bp_smc",
        "task-space SMC with BP-network auto-tuned Kp, Ki (section 5.6.3)",
        dyn,
        hold_pose,
        **overrides,
    )
