# The thesis' serial-robot simulation case (section 6.6.1): the Fanuc M-20iA tracks a
# 0.5 rad/s sinusoid from q0 = 0 under the model-based sliding mode controller of
# eqs. 6.4-6.10 (joint space). Nominal dynamics inside the controller = 0.8 x true
# (M0, C0, G0, friction); disturbance tau_d = [2 sin t, 2 sin t, 2 sin t, 2 cos t, 2 cos t, 2 cos t].
#
# Amplitudes are not given in the thesis; these stay well inside the joint limits.
# Gains are the controller's defaults: rates times the nominal inertia 0.8 M_jj(q = 0)
# (the thesis' uniform 180/120/50 would be unstable on the light wrist joints at 1 ms).
name: serial_smc
description: M-20iA, model-based SMC (eqs. 6.4-6.10), sinusoid 0.5 rad/s, thesis disturbance
seed: 1
time: {start: 0 s, stop: 10 s, step: 1 ms}

units:
  reference:
    kind: sinusoid
    options: {size: 6, unit: rad}
    parameters:
      amplitude: [0.5, 0.3, 0.3, 0.8, 0.6, 0.8]  # rad
      omega: 0.5                                  # rad/s
  disturbance:
    kind: sinusoid
    options: {size: 6, unit: N.m}
    parameters:
      amplitude: 2.0                              # N m
      omega: 1.0                                  # rad/s
      phase: [0, 0, 0, 1.5707963267948966, 1.5707963267948966, 1.5707963267948966]
  smc:
    kind: controller
    controller: smc
    fmi: 2
    period: 1 ms
    parameters: {nominal_scale: 0.8, switching: 1}
  robot:
    kind: serial_robot
    options: {solver: RK44, substeps: 1}
    parameters: {q0: 0.0, qd0: 0.0}

connections:
  - reference.y -> smc.q_d
  - reference.y_dot -> smc.qd_d
  - reference.y_ddot -> smc.qdd_d
  - robot.q -> smc.q
  - robot.qd -> smc.qd
  - smc.tau -> robot.tau
  - disturbance.y -> robot.tau_d

record:
  period: 1 ms
  signals: [reference.y, robot.q, robot.qd, smc.tau, smc.s, robot.ee_pose, disturbance.y]

metrics:
  joint_tracking:
    signal: reference.y
    minus: robot.q
    window: [1 s]            # after the transient
    stats: [mae, rmse, max_abs]
    scale: 1000
    unit: 1e-3 rad
    labels: [Joint 1, Joint 2, Joint 3, Joint 4, Joint 5, Joint 6]
  torque_rms:
    signal: smc.tau
    window: [1 s]
    stats: [rms]
    unit: N.m
    labels: [Joint 1, Joint 2, Joint 3, Joint 4, Joint 5, Joint 6]

plots:
  joint_errors:
    signals: [reference.y - robot.q]
    title: Joint tracking errors, model-based SMC
    ylabel: error (1e-3 rad)
    scale: 1000
    labels: [Joint 1, Joint 2, Joint 3, Joint 4, Joint 5, Joint 6]
  joint_errors_converged:
    signals: [reference.y - robot.q]
    title: Joint tracking errors after the transient (t >= 1 s)
    ylabel: error (1e-3 rad)
    window: [1 s]
    scale: 1000
    labels: [Joint 1, Joint 2, Joint 3, Joint 4, Joint 5, Joint 6]
  torques:
    signals: [smc.tau]
    title: Joint torques
    ylabel: torque (N m)
    labels: [Joint 1, Joint 2, Joint 3, Joint 4, Joint 5, Joint 6]
