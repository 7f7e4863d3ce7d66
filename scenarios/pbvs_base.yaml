# Position-based visual servoing of the 6-RSS parallel robot (thesis chapter 5, Fig. 5.2), the
# shared loop of pbvs_sim.yaml, pbvs_case1.yaml and pbvs_case2.yaml, with the plain SMC:
#
#   robot (1 ms, position mode, built-in joint PID eq. 5.48)
#     -> camera (C-Track 780 model, 29 Hz: platform measured in the base target's frame)
#     -> akf (eqs. 3.5-3.15, 29 Hz) -> ctrl (task-space SMC eqs. 5.4-5.10, 29 Hz)
#     -> transformer (eq. 5.49, 1 ms, inverts the built-in PID) -> robot.theta_d
#
# The robot's base frame is the world frame of the camera: the base target rests at the zero
# pose and the camera bar looks at the robot from 2.8 m; `platform_rel` (the platform in the
# base target's frame) is then the measured pose in the plant's base frame, Z-Y-X (eq. 3.3).
# The controller's nominal model is 0.8 x the true one. The transformer starts from the
# built-in PID's preload at pose0 (build option pose0, same as the robot's).
#
# Reference: the finite Fourier series of eq. 5.47 (section 5.6.1), omega0 = 0.1 rad/s,
# n = 5, from [0, 0, 0.118, 0, 0, 0] at rest. The coefficients are per-axis amplitudes
# A = [2, 2, 1.5, 4, 4, 4] 1e-3 (m/s, rad/s) times s^j = [0.6, -0.2, -0.4, 0, 0] and
# c^j = [0.4, 0.3, -0.2, -0.1, 0]: sum_j s^j = 0 and sum_j j c^j = 0 make the initial velocity
# and acceleration zero, x0 = start + sum_j c^j / (omega0 j). The motion spans -3.7..29.5 mm in
# x and y, 115..140 mm in z and -0.007..0.059 rad in the angles; cranks stay in -0.04..0.46 rad,
# inside the singularity-free range of +-0.9948 rad.
name: pbvs_base
description: 6-RSS PBVS loop (camera, AKF, task-space SMC, transformer), Fourier reference
seed: 5
time: {start: 0 s, stop: 30 s, step: 1 ms}

units:
  reference:
    kind: fourier
    period: 34.483 ms        # read only by the 29 Hz controller (and the 29 Hz record)
    options: {size: 6, harmonics: 5}
    parameters:
      omega0: 0.1                                            # rad/s
      s: [0.0012, -0.0004, -0.0008, 0, 0,  0.0012, -0.0004, -0.0008, 0, 0,
          0.0009, -0.0003, -0.0006, 0, 0,  0.0024, -0.0008, -0.0016, 0, 0,
          0.0024, -0.0008, -0.0016, 0, 0,  0.0024, -0.0008, -0.0016, 0, 0]
      c: [0.0008, 0.0006, -0.0004, -0.0002, 0,  0.0008, 0.0006, -0.0004, -0.0002, 0,
          0.0006, 0.00045, -0.0003, -0.00015, 0,  0.0016, 0.0012, -0.0008, -0.0004, 0,
          0.0016, 0.0012, -0.0008, -0.0004, 0,  0.0016, 0.0012, -0.0008, -0.0004, 0]
      x0: [0.009166666666666667, 0.009166666666666667, 0.124875,
           0.018333333333333333, 0.018333333333333333, 0.018333333333333333]
  robot:
    kind: parallel_robot
    options: {input_mode: position}
    parameters:
      pose0: [0, 0, 0.118, 0, 0, 0]
  base_pose:
    kind: constant
    period: 34.483 ms        # read only by the 29 Hz camera
    options: {size: 6}
    parameters: {value: 0.0}
  camera:
    kind: photogrammetry
    period: 34.483 ms
    options:
      targets: [platform, base]
      base_target: base
      report_frame: world
      placement: {position: [0.0, -2.8, 1.2], look_at: [0.0, 0.0, 0.1]}
      working_volume: {lower: [-0.4, -0.4, -0.1], upper: [0.4, 0.4, 0.5]}
  akf:
    kind: controller
    controller: akf
    period: 34.483 ms
    # S = per-axis variance of static measurements of this camera model (platform_rel, base
    # target at the zero pose), thesis 3.5 [99]: the mean over 7 poses of drnn_parallel's
    # reference (t = 0, 5, ..., 30 s), 200 frames each; std 38, 161, 66 um and 0.35, 0.30,
    # 0.30 e-3 rad (tests/test_drnn_parallel.py recomputes it); at 9 poses of pbvs_case1's and
    # of pbvs_case2's reference the variances are within 11 % of these. The thesis' S (the AKF's
    # default, 14-17 um on x, y, z) is 3-12 x too small in std for this sensor: the adaptive Q
    # then takes the misassigned noise into its pose part and its rate part collapses
    # (pbvs_case2's SMC, x: 2.3e-6 -> 2.5e-8 (m/s)^2 from 10 to 20 s, tests/test_pbvs_noise.py),
    # the filter's rate gain with it (in drnn_parallel the z loop lost its damping: README,
    # chapter 6). README, chapter 5: what this changes in the chapter-5 comparisons.
    parameters:
      s_diag: [1.44e-9, 2.60e-8, 4.32e-9, 1.24e-7, 8.73e-8, 9.15e-8]   # m^2, rad^2
  ctrl:
    kind: controller
    controller: task_smc
    period: 34.483 ms
    build: {hold_pose: [0, 0, 0.118, 0, 0, 0]}   # bumpless start from the resting robot
    parameters: {nominal_scale: 0.8}
  transformer:
    kind: controller
    controller: rss_transformer
    period: 1 ms
    build: {pose0: [0, 0, 0.118, 0, 0, 0]}

connections:
  - robot.pose -> camera.platform_true
  - base_pose.y -> camera.base_true
  - camera.platform_rel -> akf.z
  - camera.platform_rel_valid -> akf.valid
  - reference.y -> ctrl.pose_d
  - reference.y_dot -> ctrl.pose_d_dot
  - reference.y_ddot -> ctrl.pose_d_ddot
  - akf.pose -> ctrl.pose
  - akf.rate -> ctrl.rate
  - ctrl.force -> transformer.force
  - robot.theta -> transformer.theta
  - transformer.theta_d -> robot.theta_d

record:
  period: 34.483 ms
  signals: [reference.y, reference.y_dot, robot.pose, robot.pose_dot, akf.pose, akf.rate,
            camera.platform_rel, ctrl.force, ctrl.tau, transformer.tau,
            ctrl.s, robot.theta, akf.q_diag]

metrics:
  pose_tracking:
    signal: reference.y
    minus: robot.pose
    window: [10 s]           # after the transient (integral build-up of the Z axis)
    stats: [mae, rmse]
    scales: [1000, 1000, 1000, 1000, 1000, 1000]
    units: [mm, mm, mm, 1e-3 rad, 1e-3 rad, 1e-3 rad]
    labels: [X position, Y position, Z position, X orientation, Y orientation, Z orientation]
  force_rms:
    signal: ctrl.force
    window: [10 s]
    stats: [rms]
    units: [N, N, N, N m, N m, N m]
    labels: [F x, F y, F z, M x, M y, M z]
  torque_rms:
    signal: ctrl.tau
    window: [10 s]
    stats: [rms]
    unit: N.m
    labels: [Crank 1, Crank 2, Crank 3, Crank 4, Crank 5, Crank 6]

plots:
  pose_errors:
    signals: [reference.y - robot.pose]
    title: Pose tracking errors
    scales: [1000, 1000, 1000, 1000, 1000, 1000]
    ylabels: [x (mm), y (mm), z (mm), alpha (1e-3 rad), beta (1e-3 rad), gamma (1e-3 rad)]
    labels: [X position, Y position, Z position, X orientation, Y orientation, Z orientation]
  pose_errors_converged:
    signals: [reference.y - robot.pose]
    title: Pose tracking errors after the transient (t >= 10 s)
    window: [10 s]
    scales: [1000, 1000, 1000, 1000, 1000, 1000]
    ylabels: [x (mm), y (mm), z (mm), alpha (1e-3 rad), beta (1e-3 rad), gamma (1e-3 rad)]
    labels: [X position, Y position, Z position, X orientation, Y orientation, Z orientation]
  forces:
    signals: [ctrl.force]
    title: Task-space generalized force
    ylabels: [F x (N), F y (N), F z (N), M x (N m), M y (N m), M z (N m)]
