# The AFP head measured by the C-Track 780 model and filtered by the adaptive Kalman filter
# (thesis sections 3.4-3.5, eqs. 3.1-3.15), on the serial robot of serial_smc.yaml.
#
# Motion: like a layup pass, smooth and at tens of mm/s: joint 1 sweeps 0.6 sin(0.05 t) rad
# about a pose with the roller pointing down in full view of the bar, so the flange moves at
# ~35 mm/s along a 1.2 m-radius arc and slows smoothly (|acceleration| <= 2 mm/s^2).
# The sensor measures the flange frame F_es in its own frame F_s at 29 Hz (34.483 ms); the AKF
# filters that pose at the same instants; `camera.serial_ee_truth` is the noise-free pose in
# F_s, so raw and filtered poses are compared with the truth in one frame (mm and 1e-3 rad).
#
# Timing: the robot and the SMC step at 34.483 ms / 40, so every sensor instant is a plant
# instant. With a 1 ms plant the sensor would read a pose up to 1 ms old (a sample-and-hold
# jitter worth 0.035 mm at 35 mm/s, more than the lateral noise) and the filter's uniform T
# would be wrong by as much.
#
# AKF settings:
# - S: per-axis variance of static measurements of this sensor model in F_s (thesis 3.5, [99]),
#   averaged over 11 poses along the pass (200 frames each); the noise grows along it.
# - Q0: a constant-velocity model driven by white acceleration of 2 mm/s^2 (2e-3 rad/s^2):
#   pose part sigma_a^2 T^4 / 4, rate part sigma_a^2 T^2. It only seeds the window.
# - |Q| rule 'estimate' with N = 80 (2.8 s): eq. 3.15 carried on the unrectified windowed
#   estimate; the rectified recursion ratchets Q up at start-up and never forgets it.
extends: serial_smc.yaml
name: sensor_akf
description: AFP head pose measured at 29 Hz (C-Track 780 model) and filtered by the AKF
time: {start: 0 s, stop: 30 s, step: 0.862075 ms}  # 34.483 ms / 40

units:
  reference:
    parameters:
      amplitude: [0.6, 0.0, 0.0, 0.0, 0.0, 0.0]         # rad
      omega: 0.05                                      # rad/s
      phase: 0.0
      offset: [-0.3, 0.3491, -0.3491, 0.0, -1.2217, 0.0] # rad, [-17, 20, -20, 0, -70, 0] deg
  smc:
    period: 0.862075 ms
    parameters: {nominal_scale: 0.8, switching: 1, dt: 0.000862075}
  robot:
    parameters:
      q0: [-0.3, 0.3491, -0.3491, 0.0, -1.2217, 0.0]
  camera:
    kind: photogrammetry
    period: 34.483 ms
    options: {targets: [serial_ee], report_frame: sensor}
  akf:
    kind: controller
    controller: akf
    fmi: 2
    period: 34.483 ms
    build: {window: 80, q_rule: estimate}
    parameters:
      dt: 0.034483
      s_diag: [3.97e-10, 3.24e-10, 1.58e-08, 3.51e-08, 3.49e-07, 3.49e-07]  # m^2, rad^2
      q0_diag: [1.414e-12, 1.414e-12, 1.414e-12, 1.414e-12, 1.414e-12, 1.414e-12,
                4.756e-09, 4.756e-09, 4.756e-09, 4.756e-09, 4.756e-09, 4.756e-09]
      p0_diag: [3.97e-10, 3.24e-10, 1.58e-08, 3.51e-08, 3.49e-07, 3.49e-07,
                2.5e-3, 2.5e-3, 2.5e-3, 2.7e-3, 2.7e-3, 2.7e-3]  # rate: (50 mm/s)^2, (3 deg/s)^2

connections:
  - reference.y -> smc.q_d
  - reference.y_dot -> smc.qd_d
  - reference.y_ddot -> smc.qdd_d
  - robot.q -> smc.q
  - robot.qd -> smc.qd
  - smc.tau -> robot.tau
  - disturbance.y -> robot.tau_d
  - robot.ee_pose -> camera.serial_ee_true
  - camera.serial_ee_pose -> akf.z
  - camera.serial_ee_valid -> akf.valid

record:
  # 0.5 ms < the master step: every master instant is a row (the stop instant too). Sensor,
  # truth and filter outputs are held between samples, so each 29 Hz sample is 40 rows and the
  # metrics weigh the samples equally.
  period: 0.5 ms
  signals: [robot.ee_pose, camera.serial_ee_truth, camera.serial_ee_pose, camera.serial_ee_valid,
            akf.pose, akf.q_diag]

metrics:
  joint_tracking: null  # of serial_smc.yaml: not the subject here
  torque_rms: null
  # window: after the start-up and one full adaptation window (N = 80 samples = 2.8 s)
  raw_pose_error:
    signal: camera.serial_ee_pose
    minus: camera.serial_ee_truth
    window: [4 s]
    stats: [rmse, mae, max_abs]
    wrap_angles: [3, 4, 5]
    scale: 1000
    units: [mm, mm, mm, 1e-3 rad, 1e-3 rad, 1e-3 rad]
    labels: [x_s, y_s, z_s, alpha_s, beta_s, gamma_s]
  filtered_pose_error:
    signal: akf.pose
    minus: camera.serial_ee_truth
    window: [4 s]
    stats: [rmse, mae, max_abs]
    wrap_angles: [3, 4, 5]
    scale: 1000
    units: [mm, mm, mm, 1e-3 rad, 1e-3 rad, 1e-3 rad]
    labels: [x_s, y_s, z_s, alpha_s, beta_s, gamma_s]

plots:
  joint_errors: null
  joint_errors_converged: null
  torques: null
  pose_raw_filtered_true:
    signals: [camera.serial_ee_pose, akf.pose, camera.serial_ee_truth]
    legend: [measured, AKF, "true"]
    title: AFP head pose in the sensor frame, 29 Hz
    window: [10 s, 12 s]
    scales: [1000, 1000, 1000, 1000, 1000, 1000]
    ylabels: [x_s (mm), y_s (mm), z_s (mm), alpha_s (1e-3 rad), beta_s (1e-3 rad),
              gamma_s (1e-3 rad)]
    labels: [x_s, y_s, z_s, alpha_s, beta_s, gamma_s]
  pose_errors:
    signals: [camera.serial_ee_pose - camera.serial_ee_truth, akf.pose - camera.serial_ee_truth]
    legend: [measured - true, AKF - true]
    title: Pose errors in the sensor frame, measured and filtered
    window: [4 s]
    wrap_angles: [3, 4, 5]
    scales: [1000, 1000, 1000, 1000, 1000, 1000]
    ylabels: [mm, mm, mm, 1e-3 rad, 1e-3 rad, 1e-3 rad]
    labels: [x_s, y_s, z_s, alpha_s, beta_s, gamma_s]
