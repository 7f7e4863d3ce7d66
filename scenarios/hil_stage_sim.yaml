# hil_stage.yaml with the stage's drive simulated in-process (the all-simulated reference of
# the hardware-in-the-loop run: same drive parameters as scenarios/hil/ecu_stage.yaml).
name: hil_stage_sim
description: rotary stage drive simulated in-process (reference of hil_stage.yaml)
time: {start: 0 s, stop: 2 s, step: 1 ms}

units:
  reference:
    kind: sinusoid
    options: {size: 1, unit: rad}
    parameters: {amplitude: 0.5, omega: 3.141592653589793}   # 0.5 Hz
  stage:
    kind: drive
    parameters: {inertia: 0.01, damping: 0.05, kp: 40.0, ki: 20.0, kd: 2.0, tau_max: 20.0}

connections:
  - reference.y -> stage.q_ref

record:
  period: 1 ms
  signals: [reference.y, stage.q]

metrics:
  stage_tracking:
    signal: reference.y
    minus: stage.q
    window: [0.5 s]
    stats: [rmse, max_abs]
    scale: 1000
