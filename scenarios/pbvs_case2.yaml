# Thesis section 5.6.3, Case 2 (Table 5.3, Fig. 5.10): the PBVS loop of pbvs_base.yaml with
# the four task-space controllers, finite Fourier series reference (eq. 5.47) with
# omega0 = 0.12 rad/s, n = 5, from the experiment's start pose [0, 0, 0.116, 0, 0, 0] at rest
# (robot, controller hold pose and transformer preload all moved there).
#
# Reference: pbvs_base.yaml's coefficients s^j, c^j (sum_j s^j = 0 and sum_j j c^j = 0: zero
# initial velocity and acceleration), with x0 = start + sum_j c^j / (omega0 j) recomputed for
# omega0 = 0.12 rad/s. Peak speeds are those of pbvs_base.yaml (the coefficients are rates);
# the positions span 1/1.2 of its range.
#
# Controllers (compare.variants): SMC (eqs. 5.4-5.10), SN-SMC, BP-SMC and RBF-SMC (Kp, Ki
# auto-tuned through a single neuron, a BP network or an RBF network: controllers/tuned_smc.py),
# all from the task SMC's default gains. 20 s simulated, tables after the 10 s transient.
extends: pbvs_base.yaml
name: pbvs_case2
description: PBVS Case 2 (section 5.6.3), Fourier omega0 = 0.12 rad/s, four controllers
time: {stop: 20 s}

units:
  reference:
    parameters:
      omega0: 0.12                                                 # rad/s
      x0: [0.007638888888888889, 0.007638888888888889, 0.12172916666666667,
           0.015277777777777777, 0.015277777777777777, 0.015277777777777777]
  robot:
    parameters: {pose0: [0, 0, 0.116, 0, 0, 0]}
  ctrl:
    build: {hold_pose: [0, 0, 0.116, 0, 0, 0]}
  transformer:
    build: {pose0: [0, 0, 0.116, 0, 0, 0]}

metrics:
  control_effort:            # Fig. 5.11: RMS of the control signals (crank torques)
    signal: ctrl.tau
    window: [10 s]
    stats: [rms]
    unit: N.m
    labels: [Crank 1, Crank 2, Crank 3, Crank 4, Crank 5, Crank 6]

compare:
  variants:
    RBF-SMC:
      units: {ctrl: {controller: rbf_smc}}
      record: &tuned_record
        signals: [reference.y, reference.y_dot, robot.pose, robot.pose_dot, akf.pose, akf.rate,
                  camera.platform_rel, ctrl.force, ctrl.tau, transformer.tau,
                  ctrl.s, robot.theta, ctrl.Kp_k, ctrl.Ki_k, ctrl.mu_k, ctrl.eta_k,
                  akf.q_diag]
      plots: &tuned_plots
        gains_p: {signals: [ctrl.Kp_k], title: Tuned proportional gains Kp (eq. 5.19)}
        gains_i: {signals: [ctrl.Ki_k], title: Tuned integral gains Ki (eq. 5.19)}
    BP-SMC:
      units: {ctrl: {controller: bp_smc}}
      record: *tuned_record
      plots: *tuned_plots
    SN-SMC:
      units: {ctrl: {controller: sn_smc}}
      record: *tuned_record
      plots: *tuned_plots
    SMC: {units: {ctrl: {controller: task_smc}}}
  tables: [pose_tracking, control_effort]
  plots: [pose_errors, pose_errors_converged]
