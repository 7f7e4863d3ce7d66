# Thesis section 5.6.3, Case 1 (Table 5.2, Fig. 5.9): the PBVS loop of pbvs_base.yaml with
# the four task-space controllers, sinusoid reference of 0.5 rad/s, from the experiment's
# start pose [0, 0, 0.116, 0, 0, 0] at rest (robot, controller hold pose and transformer
# preload all moved there).
#
# Reference: a one-harmonic Fourier series (eq. 5.47 with n = 1) is a sinusoid,
#   X_d = X_0 - (c / omega0) cos(omega0 t) = start + A (1 - cos(omega0 t)),  c = A omega0,
# which starts at rest in position and velocity. The thesis gives no amplitudes; chosen
# A = [10, 10, 8] mm and [0.03, 0.03, 0.03] rad: the motion spans 0..20 mm in x, y, 116..132 mm
# in z and 0..0.06 rad in the angles, the range of pbvs_base.yaml's Fourier motion (inside the
# nominal model's ellipsoid and the crank range of +-0.9948 rad), peak speed A omega0 = 5 mm/s.
#
# Controllers (compare.variants): SMC (eqs. 5.4-5.10), SN-SMC, BP-SMC and RBF-SMC (Kp, Ki
# auto-tuned through a single neuron, a BP network or an RBF network: controllers/tuned_smc.py),
# all from the task SMC's default gains. 20 s simulated, tables after the 10 s transient.
# The tuned gains stay in the box of controllers/tuned_smc.py (0.25..2 x, Ki / Ki0 <= (Kp / Kp0)^2);
# with the former box (0.25..4) the SN-SMC's run diverged at 15.345 s (README, chapter 5).
extends: pbvs_base.yaml
name: pbvs_case1
description: PBVS Case 1 (section 5.6.3), sinusoid 0.5 rad/s, four controllers
time: {stop: 20 s}

units:
  reference:
    options: {size: 6, harmonics: 1}
    parameters:
      omega0: 0.5                                                  # rad/s
      s: [0, 0, 0, 0, 0, 0]
      c: [0.005, 0.005, 0.004, 0.015, 0.015, 0.015]                # A omega0
      x0: [0.01, 0.01, 0.124, 0.03, 0.03, 0.03]                    # start + A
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
