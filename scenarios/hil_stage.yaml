# The rotary stage with its drive behind a CAN bus (hardware in the loop). The simulation
# publishes the stage command over Zenoh; `cosim bridge` sends it as a CAN frame; the drive
# (here `cosim ecu-sim`, the stage's inertia, viscous friction and built-in PID of eq. 5.48)
# answers with its measured angle. `launch: true` starts the python-can-remote hub, the bridge
# and the ECU as child processes on free loopback ports and stops them at the end.
#
# sync: lockstep -> the ECU steps once per command: the run equals hil_stage_sim.yaml (the same
#   drive simulated in-process) to the codec's quantisation, 0.1 urad on the command and on the
#   measured angle (half a count each way): |stage.q difference| <= 2e-7 rad.
# `cosim run scenarios/hil_stage.yaml --realtime` paces the same run to the wall clock and
# reports the overruns. On real hardware: launch: false and the bridge file's `can:` changed.
name: hil_stage
description: rotary stage drive behind a CAN bus (Zenoh -> bridge -> CAN -> ECU and back)
time: {start: 0 s, stop: 2 s, step: 1 ms}

units:
  reference:
    kind: sinusoid
    options: {size: 1, unit: rad}
    parameters: {amplitude: 0.5, omega: 3.141592653589793}   # 0.5 Hz
  stage:
    kind: hil_drive
    options: {bridge: hil/bridge_remote.yaml, ecu: hil/ecu_stage.yaml, launch: true,
              sync: lockstep}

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
