# Bridge between the simulation (Zenoh) and the rotary stage's drive on a CAN bus.
# Here the bus is the python-can-remote hub on this machine:
#   python -m can_remote --interface virtual --channel hub --host 127.0.0.1 --port 54701
# On real hardware only `can:` changes, e.g.
#   can: {interface: socketcan, channel: can0, fd: true}
name: stage_bridge
can: {interface: remote, channel: "ws://127.0.0.1:54701/", fd: true}
zenoh:
  listen: ["tcp/127.0.0.1:7460"]   # the simulation side connects here
status_key: afp-cosim/hil/stage/status
heartbeat: {tx_id: 0x700, rx_id: 0x701, node: 1, period: 20 ms}   # lost after 50 ms
routes:
  stage_command:                   # simulation -> drive: desired stage angle
    key: afp-cosim/hil/stage/command
    can_id: 0x201
    direction: to_can
    codec: position_command
    period: 2 ms
    timeout: 50 ms
    safe: hold
  stage_position:                  # drive -> simulation: measured stage angle and status
    key: afp-cosim/hil/stage/position
    can_id: 0x181
    direction: from_can
    codec: feedback
    period: 1 ms
    timeout: 50 ms
