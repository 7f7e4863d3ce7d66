# Thesis section 5.6.1 (simulation, Table 5.1): the PBVS loop of pbvs_base.yaml with the plain
# SMC against the RBF-SMC (Kp, Ki auto-tuned through an RBF identification network,
# eqs. 5.12-5.22, controllers/rbf_tuner.py). Reference: the finite Fourier series of eq. 5.47
# with omega0 = 0.1 rad/s, n = 5, from [0, 0, 0.118, 0, 0, 0] at rest (as pbvs_base.yaml).
# Both start from the task SMC's default gains (the thesis' 100 I is unstable at 29 Hz here:
# controllers/task_smc.py). 20 s simulated; the tables are taken after the 10 s transient.
extends: pbvs_base.yaml
name: pbvs_sim
description: PBVS simulation (section 5.6.1), SMC against RBF-SMC, Fourier reference
time: {stop: 20 s}

metrics:
  control_effort:            # Fig. 5.11: the control signals' RMS (no `minus`: RMSE = RMS)
    signal: ctrl.tau
    window: [10 s]
    stats: [mae, rmse]
    unit: N.m
    labels: [Crank 1, Crank 2, Crank 3, Crank 4, Crank 5, Crank 6]

compare:
  variants:
    SMC: {units: {ctrl: {controller: task_smc}}}
    RBF-SMC:
      units: {ctrl: {controller: rbf_smc}}
      record:
        signals: [reference.y, reference.y_dot, robot.pose, robot.pose_dot, akf.pose, akf.rate,
                  camera.platform_rel, ctrl.force, ctrl.tau, transformer.tau,
                  ctrl.s, robot.theta, ctrl.Kp_k, ctrl.Ki_k, ctrl.mu_k, ctrl.eta_k,
                  akf.q_diag]
      plots:
        gains_p: {signals: [ctrl.Kp_k], title: Tuned proportional gains Kp (eq. 5.19)}
        gains_i: {signals: [ctrl.Ki_k], title: Tuned integral gains Ki (eq. 5.19)}
  tables: [pose_tracking, control_effort]
  plots: [pose_errors, pose_errors_converged]
