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
# its motion (robot.dU_true) for the estimate's error.
extends: serial_smc.yaml
name: drnn_serial
description: M-20iA, DRNN/RNN/RBF-ASMC vs SMC (section 6.6.1), sinusoid 0.5 rad/s, disturbance

units:
  smc:
    controller: drnn_asmc

record:
  signals: [reference.y, robot.q, robot.qd, smc.tau, smc.s, smc.dU_hat, disturbance.y]

compare:
  variants:
    DRNN-ASMC: {units: {smc: {controller: drnn_asmc}}}
    RNN-ASMC: {units: {smc: {controller: rnn_asmc}}}
    RBF-ASMC: {units: {smc: {controller: rbf_asmc}}}
    SMC:
      units: {smc: {controller: smc}}
      record: {signals: [reference.y, robot.q, robot.qd, smc.tau, smc.s, disturbance.y]}
  tables: [joint_tracking, torque_rms]
  plots: [joint_errors, joint_errors_converged]
