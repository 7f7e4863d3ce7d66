# Thesis section 6.6.1, serial robot (Table 6.1 layout, Figs. 6.5, 6.7, 6.9): the M-20iA case
# of serial_smc.yaml (0.5 rad/s sinusoid from q0 = 0, nominal model 0.8 x true, disturbance
# tau_d = [2 sin t, 2 sin t, 2 sin t, 2 cos t, 2 cos t, 2 cos t] N m) under four joint-space
# controllers:
#   DRNN-ASMC  eq. 6.20 with the DRNN estimate (3 Gaussian layers x 6 nodes, W_n feedback)
#   RNN-ASMC   one recurrent Gaussian layer;  RBF-ASMC  one Gaussian layer, no feedback
#   SMC        eqs. 6.4-6.10 (controllers/smc.py), no estimate
# Every controller uses smc.py's default gains (rates x nominal inertia) with the boundary
# layer sat(s / phi); the networks use the thesis' initial values (weights 1, widths 1.2,
# centres 1.5, spread +-0.25 to break the nodes' symmetry) and the same adaptation rates
# (controllers/asmc.py). The robot outputs the true lumped uncertainty dU of eq. 6.9 along
# its motion (robot.dU_true, relative to its nominal_scale 0.8): `estimate_error` is
# dU - dU_hat (for the SMC, whose estimate is 0, dU itself).
extends: serial_smc.yaml
name: drnn_serial
description: M-20iA, DRNN/RNN/RBF-ASMC vs SMC (section 6.6.1), sinusoid 0.5 rad/s, disturbance

units:
  smc:
    controller: drnn_asmc

record:
  signals: [reference.y, robot.q, robot.qd, smc.tau, smc.s, smc.dU_hat, robot.dU_true,
            disturbance.y]

metrics:
  estimate_error:
    signal: robot.dU_true
    minus: smc.dU_hat
    window: [1 s]
    stats: [rms]
    unit: N.m
    labels: [Joint 1, Joint 2, Joint 3, Joint 4, Joint 5, Joint 6]

plots:
  estimate:
    signals: [robot.dU_true, smc.dU_hat]
    title: Lumped uncertainty dU (eq. 6.9, from the plant) and its estimate (eq. 6.18)
    ylabel: N m
    labels: [Joint 1, Joint 2, Joint 3, Joint 4, Joint 5, Joint 6]

compare:
  variants:
    DRNN-ASMC: {units: {smc: {controller: drnn_asmc}}}
    RNN-ASMC: {units: {smc: {controller: rnn_asmc}}}
    RBF-ASMC: {units: {smc: {controller: rbf_asmc}}}
    SMC:
      units: {smc: {controller: smc}}
      record: {signals: [reference.y, robot.q, robot.qd, smc.tau, smc.s, robot.dU_true,
                         disturbance.y]}
      metrics: {estimate_error: {minus: null}}
      plots: {estimate: null}
  tables: [joint_tracking, torque_rms, estimate_error]
  plots: [joint_errors, joint_errors_converged]
