# The cooperative fiber layup of the 13-DOF cell (thesis 3.3, 4.3-4.5, 6.3, 6.6.2; Figs. 3.4,
# 6.1, 6.6): a continuous 0-degree fiber path over branches 1 and 2 of the Y mandrel.
#
#   computer1: lead (serial reference) -> serial_ctrl (DRNN-ASMC, joint space, 1 ms) -> serial
#              (M-20iA, 1 ms); camera (C-Track 780, 29 Hz: AFP head, platform, base) ->
#              akf_serial (E_a) and akf_platform (X_a); the trigger E_a = E_at (29 Hz)
#   computer2: follow (parallel reference) -> ctrl (task-space DRNN-ASMC, PBVS, 29 Hz) -> transformer
#              (1 ms) -> parallel (6-RSS, built-in joint PID)
#
# The references are planned when the scenario is built (kind layup_reference, planning/
# cooperative.py; deterministic): the serial robot goes from `home` to the start of the trunk's
# path (a time-jerk optimal joint plan), lays branch 1 (roller normal to the surface at
# d = 0.015 m, by inverse kinematics) while the parallel robot stands still, pivots about the
# surface normal at the junction A and rests there. The trigger fires at the first 29 Hz sample
# at which the AKF-filtered flange pose E_a is within 0.2 mm and 2 mrad (per Euler angle,
# wrapped) of E_at, the flange pose with the roller at A; from that instant both robots play the
# branch-2 leader-follower plan (eqs. 4.2, 4.21-4.24), the parallel robot compensating so that
# the roller stays normal at d and joint 5 below 120 deg.
#
# Controllers: the chapter-6 DRNN-ASMCs (eq. 6.20): joint space for the serial robot
# (controllers/asmc.py, drnn_serial's settings), task space for the parallel robot
# (controllers/task_asmc.py, drnn_parallel's settings). Nominal models are 0.8 x true; the
# thesis' disturbance acts on the serial robot. The parallel robot's base sits at `base` in the
# serial robot's frame (an estimate: planning.cooperative.CELL_BASE); the camera sees both.
# The mandrel turns by 8 deg about B over branch 2 (option end_turn), which keeps joint 5 at
# <= 117.5 deg; without it the path would take joint 5 past 120 deg. Measured bands: README.
name: cooperative_layup
description: cooperative layup over branches 1 and 2, leader-follower, event trigger E_a = E_at
seed: 12
time: {start: 0 s, stop: 13.5 s, step: 1 ms}

units:
  lead:
    kind: layup_reference
    options:
      robot: serial
      plan: leader_follower
      parallel_base: &base [0.6, -0.4, 0.35, 3.141592653589793, 0.0, 0.0]
      home: &home [-0.8726646259971648, 0.17453292519943295, -0.6981317003064122,   # deg -50, 10, -40,
                   2.443460952792061, 1.7453292519943295, -0.2617993877991494]      # 140, 100, -15
  target:                    # E_at, the flange pose with the roller at A (world), a constant
    kind: layup_reference
    period: 34.483 ms
    options: {robot: target, plan: leader_follower, parallel_base: *base, home: *home}
  disturbance:
    kind: sinusoid
    options: {size: 6, unit: N.m}
    parameters:
      amplitude: 2.0
      omega: 1.0
      phase: [0, 0, 0, 1.5707963267948966, 1.5707963267948966, 1.5707963267948966]
  serial_ctrl:
    kind: controller
    controller: drnn_asmc
    fmi: 2
    period: 1 ms
    parameters: {nominal_scale: 0.8, switching: 1}
  serial:
    kind: serial_robot
    options: {solver: RK44, substeps: 1}
    parameters: {q0: *home}

  follow:
    kind: layup_reference
    period: 34.483 ms        # read by the 29 Hz task-space controller
    options: {robot: parallel, plan: leader_follower, parallel_base: *base, home: *home}
  parallel:
    kind: parallel_robot
    options: {input_mode: position}
    parameters: {pose0: [0, 0, 0.116, 0, 0, 0]}
  ctrl:
    kind: controller
    controller: task_drnn_asmc
    period: 34.483 ms
    build: {hold_pose: [0, 0, 0.116, 0, 0, 0]}   # bumpless start from the resting robot
    parameters: {nominal_scale: 0.8}
  transformer:
    kind: controller
    controller: rss_transformer
    period: 1 ms
    build: {pose0: [0, 0, 0.116, 0, 0, 0]}

  base_pose:
    kind: constant
    period: 34.483 ms        # the base target in its mount frame (the base itself): zero
    options: {size: 6}
    parameters: {value: 0.0}
  camera:
    kind: photogrammetry
    period: 34.483 ms
    options:
      targets: [serial_ee, platform, base]
      base_target: base
      report_frame: world
      mounts: {platform: *base, base: *base}
      placement: {position: [2.6, -2.4, 1.5], look_at: [0.6, -0.5, 0.6]}
      working_volume: {lower: [0.2, -1.0, 0.2], upper: [1.2, 0.2, 1.0]}
  akf_serial:                # E_a: the AFP head (flange) in the world, for the trigger
    kind: controller
    controller: akf
    period: 34.483 ms
    build: {window: 80, q_rule: estimate}
    parameters:
      # S: per-axis variance of 300 static frames of this camera model at A (world frame;
      # thesis 3.5: tests/camera_noise.py, recomputed by tests/test_cooperative_layup.py)
      s_diag: [6.0e-09, 4.2e-09, 1.4e-09, 4.2e-07, 1.3e-07, 4.8e-07]  # m^2, rad^2
      q0_diag: [1.414e-12, 1.414e-12, 1.414e-12, 1.414e-12, 1.414e-12, 1.414e-12,
                4.756e-09, 4.756e-09, 4.756e-09, 4.756e-09, 4.756e-09, 4.756e-09]
      p0_diag: [6.0e-09, 4.2e-09, 1.4e-09, 4.2e-07, 1.3e-07, 4.8e-07,
                2.5e-3, 2.5e-3, 2.5e-3, 2.7e-3, 2.7e-3, 2.7e-3]
  akf_platform:              # X_a: the platform in the base target's frame (the PBVS chain's AKF)
    kind: controller
    controller: akf
    period: 34.483 ms
    # S: the thesis' (the AKF's default), NOT this camera's static noise (thesis 3.5, [99];
    # tests/camera_noise.py measures it: std 121, 118, 63 um and 0.35, 0.28, 0.26 mrad over the
    # home pose and 5 follower poses, 4-9 x the thesis' in position). With the camera's S the
    # adaptive Q's rate part shrinks over the 8 s the platform rests before the trigger (x:
    # 1.9e-7 against 9.6e-6 (m/s)^2 at the trigger), the filtered rate then lags the follower's
    # start and the branch-2 bands get worse: stand-off -1.8 .. +2.2 mm (thesis S: -0.25 ..
    # +1.9), normal 1.64 deg (0.73; target 1 deg); windows 10/40 or the 'estimate' rule did
    # not mend it (README). tests/test_cooperative_layup.py recomputes the camera's S.

events:
  trigger:                   # E_a = E_at: 0.2 mm on the position, 2 mrad on each angle
    when: >-
      norm(akf_serial.pose[0:3] - target.E_at[0:3]) <= 0.0002
      and max(abs(wrap(akf_serial.pose[3:6] - target.E_at[3:6]))) <= 0.002
    period: 34.483 ms

connections:
  - trigger.raised -> lead.start
  - trigger.raised -> follow.start
  - lead.y -> serial_ctrl.q_d
  - lead.y_dot -> serial_ctrl.qd_d
  - lead.y_ddot -> serial_ctrl.qdd_d
  - serial.q -> serial_ctrl.q
  - serial.qd -> serial_ctrl.qd
  - serial_ctrl.tau -> serial.tau
  - disturbance.y -> serial.tau_d
  - serial.ee_pose -> camera.serial_ee_true
  - parallel.pose -> camera.platform_true
  - base_pose.y -> camera.base_true
  - camera.serial_ee_pose -> akf_serial.z
  - camera.serial_ee_valid -> akf_serial.valid
  - camera.platform_rel -> akf_platform.z
  - camera.platform_rel_valid -> akf_platform.valid
  - follow.y -> ctrl.pose_d
  - follow.y_dot -> ctrl.pose_d_dot
  - follow.y_ddot -> ctrl.pose_d_ddot
  - akf_platform.pose -> ctrl.pose
  - akf_platform.rate -> ctrl.rate
  - ctrl.force -> transformer.force
  - parallel.theta -> transformer.theta
  - transformer.theta_d -> parallel.theta_d

partitions:
  computer1: [lead, target, disturbance, serial_ctrl, serial, base_pose, camera, akf_serial,
              akf_platform, trigger]
  computer2: [follow, parallel, ctrl, transformer]

link:
  zenoh:
    listen: {computer2: [tcp/127.0.0.1:7449]}
    connect: {computer1: [tcp/127.0.0.1:7449]}
    lease: 1 s

record:
  period: 5 ms
  signals: [lead.y, lead.roller_d, target.E_at, serial.q, serial.qd, serial.roller_pose,
            serial.ee_pose, serial_ctrl.tau, follow.y, parallel.pose, parallel.mandrel_pose,
            parallel.theta, transformer.tau, ctrl.force, akf_serial.pose, akf_platform.pose,
            camera.serial_ee_valid, camera.platform_rel_valid, trigger.raised, trigger.at]

metrics:
  joint_tracking:            # Table 4.1 layout, the whole run after the first 0.5 s
    signal: lead.y
    minus: serial.q
    window: [0.5 s]
    stats: [mae, rmse]
    scale: 1000
    unit: 1e-3 rad
    labels: [Joint 1, Joint 2, Joint 3, Joint 4, Joint 5, Joint 6]
  pose_tracking:             # Table 4.2 layout
    signal: follow.y
    minus: parallel.pose
    window: [0.5 s]
    stats: [mae, rmse]
    scales: [1000, 1000, 1000, 1000, 1000, 1000]
    units: [mm, mm, mm, 1e-3 rad, 1e-3 rad, 1e-3 rad]
    labels: [X position, Y position, Z position, X orientation, Y orientation, Z orientation]
  roller_tracking:           # Table 4.3 layout (one column)
    signal: lead.roller_d
    minus: serial.roller_pose
    components: [0, 1, 2]
    window: [0.5 s]
    stats: [mae, rmse]
    scale: 1000
    unit: mm
    labels: [X position, Y position, Z position]
  crank_torque:              # the 6-RSS crank torques the built-in PID is driven to (eq. 5.49): the
    signal: transformer.tau  # thesis gives no actuator torque limit (planning/cell_check.py)
    stats: [max_abs, rms]
    unit: N m
    labels: [Crank 1, Crank 2, Crank 3, Crank 4, Crank 5, Crank 6]

plots:
  joint_errors:              # Fig. 4.10
    signals: [lead.y - serial.q]
    title: Serial robot joint tracking errors (DRNN-ASMC)
    ylabel: error (1e-3 rad)
    scale: 1000
    labels: [Joint 1, Joint 2, Joint 3, Joint 4, Joint 5, Joint 6]
  pose_errors:               # Fig. 4.11
    signals: [follow.y - parallel.pose]
    title: Parallel robot pose tracking errors (PBVS, task-space DRNN-ASMC)
    scales: [1000, 1000, 1000, 1000, 1000, 1000]
    ylabels: [x (mm), y (mm), z (mm), alpha (1e-3 rad), beta (1e-3 rad), gamma (1e-3 rad)]
    labels: [X position, Y position, Z position, X orientation, Y orientation, Z orientation]
  roller_errors:             # Fig. 4.12
    signals: [lead.roller_d - serial.roller_pose]
    title: Roller position tracking errors
    components: [0, 1, 2]
    scale: 1000
    ylabel: error (mm)
    labels: [X position, Y position, Z position]
