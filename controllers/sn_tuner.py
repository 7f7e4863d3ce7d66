"""SN-SMC: the task SMC with Kp, Ki tuned through a single sigmoid neuron (section 5.6.3).

Per axis one neuron in the RBF's role (controllers/tuned_smc.py), threshold 0.6, weights
starting at 1, learning rates 0.2 (section 5.6.3):

    X_f~ = 4 (sig(w_1 x~_1 + w_2 x~_2 - 0.6) - 1/2),   sig(z) = 1 / (1 + exp(-z))

The fixed output map takes the neuron's (0, 1) onto (-2, 2), the range of the normalised pose
it predicts. One neuron has no symmetry to break.
"""

from __future__ import annotations

import casadi as ca

from controllers.bp_tuner import THRESHOLD, sigmoid
from controllers.tuned_smc import (
    BUILD_OPTIONS,  # noqa: F401 - registry.build_options reads it
    Identifier,
    make_tuned_smc,
)

OUTPUT_GAIN = 4.0


def sn_predict(x: ca.SX, theta: ca.SX) -> ca.SX:
    """theta = [w_1, w_2]."""
    return OUTPUT_GAIN * (sigmoid(theta[0] * x[0] + theta[1] * x[1] - THRESHOLD) - 0.5)


def sn_identifier() -> Identifier:
    return Identifier("sn", (1.0, 1.0), sn_predict)


def make_sn_smc(dyn=None, hold_pose=None, **overrides):
    """SN-SMC as a StepFunction (see controllers/tuned_smc.py for ports and parameters)."""
    return make_tuned_smc(
        sn_identifier(),
        "sn_smc",
        "task-space SMC with single-neuron auto-tuned Kp, Ki (section 5.6.3)",
        dyn,
        hold_pose,
        **overrides,
    )
