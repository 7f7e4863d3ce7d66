# Thesis section 6.6.1, parallel robot (Table 6.2 layout, Figs. 6.5, 6.8, 6.9): the PBVS loop
# of pbvs_base.yaml (camera 29 Hz -> AKF -> task-space controller -> torque-to-position
# transformer -> built-in joint PID) from the chapter-6 start pose [0, 0, 0.116, 0, 0, 0] at
# rest, finite Fourier series reference of eq. 5.47 (omega0 = 0.1 rad/s, n = 5, pbvs_base's
# coefficients; x0 recomputed for the 0.116 m start so velocity and acceleration start at 0),
# under four task-space controllers:
#   DRNN-ASMC, RNN-ASMC, RBF-ASMC  eq. 6.20 in task space (controllers/task_asmc.py)
#   SMC                            eqs. 5.4-5.10 (controllers/task_smc.py), no estimate
# All four use task_smc's default gains (rates x nominal inertia: the thesis' 160/100/40 are
# unstable at 29 Hz on this model) and the bumpless start; the networks the thesis' initial
# values. The robot outputs the true task-space lumped uncertainty (robot.dU_true: 0.2 x the
# generalized force its cranks apply, eq. 6.3); `estimate_error` is dU - dU_hat (for the SMC
# dU itself). The AKF's S is the camera model's static noise (see units.akf). 30 s simulated,
# tables after the 10 s transient.
extends: pbvs_base.yaml
name: drnn_parallel
description: 6-RSS PBVS, DRNN/RNN/RBF-ASMC vs SMC (section 6.6.1), Fourier omega0 = 0.1 rad/s

units:
  reference:
    parameters:
      x0: [0.009166666666666667, 0.009166666666666667, 0.122875,
           0.018333333333333333, 0.018333333333333333, 0.018333333333333333]
  robot:
    parameters: {pose0: [0, 0, 0.116, 0, 0, 0]}
  ctrl:
    controller: task_drnn_asmc
    build: {hold_pose: [0, 0, 0.116, 0, 0, 0]}
  transformer:
    build: {pose0: [0, 0, 0.116, 0, 0, 0]}
  akf:
    # S = per-axis variance of static measurements of this camera model (platform_rel, base
    # target at the zero pose), thesis 3.5 [99]: the mean over 7 poses of the reference (t = 0,
    # 5, ..., 30 s), 200 frames each; std 38, 161, 66 um and 0.35, 0.30, 0.30 e-3 rad. The
    # thesis' S of pbvs_base (14-17 um on x, y, z) is 3-12 x too small in std for this sensor:
    # the adaptive Q then takes the misassigned noise into the pose part and its rate part
    # collapses (z: 3e-6 -> 2e-8 (m/s)^2 at 22-24 s), the AKF's z rate lags by ~1 s and the
    # 29 Hz z loop loses its damping (README, chapter 6).
    parameters:
      s_diag: [1.44e-9, 2.60e-8, 4.32e-9, 1.24e-7, 8.73e-8, 9.15e-8]   # m^2, rad^2

record:
  signals: [reference.y, reference.y_dot, robot.pose, robot.pose_dot, akf.pose, akf.rate,
            camera.platform_rel, ctrl.force, ctrl.tau, transformer.tau, ctrl.s, robot.theta,
            ctrl.dU_hat, robot.dU_true, akf.q_diag]

metrics:
  control_effort:            # Fig. 6.9: RMS of the control signals (crank torques)
    signal: ctrl.tau
    window: [10 s]
    stats: [rms]
    unit: N.m
    labels: [Crank 1, Crank 2, Crank 3, Crank 4, Crank 5, Crank 6]
  estimate_error:
    signal: robot.dU_true
    minus: ctrl.dU_hat
    window: [10 s]
    stats: [rms]
    units: [N, N, N, N m, N m, N m]
    labels: [F x, F y, F z, M x, M y, M z]

plots:
  estimate:
    signals: [robot.dU_true, ctrl.dU_hat]
    title: Lumped uncertainty in task space (from the plant) and its estimate (eq. 6.18)
    ylabels: [F x (N), F y (N), F z (N), M x (N m), M y (N m), M z (N m)]

compare:
  variants:
    DRNN-ASMC: {units: {ctrl: {controller: task_drnn_asmc}}}
    RNN-ASMC: {units: {ctrl: {controller: task_rnn_asmc}}}
    RBF-ASMC: {units: {ctrl: {controller: task_rbf_asmc}}}
    SMC:
      units: {ctrl: {controller: task_smc}}
      record: {signals: [reference.y, reference.y_dot, robot.pose, robot.pose_dot, akf.pose,
                         akf.rate, camera.platform_rel, ctrl.force, ctrl.tau, transformer.tau,
                         ctrl.s, robot.theta, robot.dU_true, akf.q_diag]}
      metrics: {estimate_error: {minus: null}}
      plots: {estimate: null}
  tables: [pose_tracking, control_effort, estimate_error]
  plots: [pose_errors, pose_errors_converged]
