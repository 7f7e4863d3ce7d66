# Simulated drive of the rotary stage: inertia + viscous friction with its built-in PID
# (eq. 5.48), stepped at 1 kHz, on the same bus as bridge_remote.yaml.
name: stage_ecu
can: {interface: remote, channel: "ws://127.0.0.1:54701/", fd: true}
node: 2
ids: {command: 0x201, feedback: 0x181, heartbeat: 0x701, bridge_heartbeat: 0x700}
mode: realtime
period: 1 ms
heartbeat_period: 20 ms
watchdog: 100 ms
drive: {inertia: 0.01, damping: 0.05, kp: 40.0, ki: 20.0, kd: 2.0, tau_max: 20.0}
