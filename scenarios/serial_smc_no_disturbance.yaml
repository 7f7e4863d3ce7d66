# The serial_smc case with the disturbance switched off: what the SMC leaves of the model
# error alone (nominal = 0.8 x true). Compare results/serial_smc_no_disturbance/metrics.md
# with results/serial_smc/metrics.md.
extends: serial_smc.yaml
name: serial_smc_no_disturbance
description: M-20iA, model-based SMC (eqs. 6.4-6.10), sinusoid 0.5 rad/s, no disturbance
units:
  disturbance:
    parameters: {amplitude: 0.0}
