# The PBVS loop of pbvs_base.yaml split over two computers as the thesis splits the cell
# (sections 3.2-3.3, Fig. 3.3-3.4): computer 1 runs the C-Track 780 and the adaptive Kalman
# filter, computer 2 the 6-RSS parallel robot, its task-space controller and the transformer.
#
#   computer2                                   computer1
#   robot.pose (true platform pose, 1 ms)  ---> camera.platform_true (29 Hz)
#   ctrl.pose, ctrl.rate (29 Hz)           <--- akf.pose, akf.rate (29 Hz, feedthrough)
#
# `cosim run scenarios/pbvs_split.yaml` runs both partitions in one process (the reference);
# `--spawn` runs each as its own process linked by Zenoh on loopback, and the merged
# timeseries.csv is byte-identical to the one-process file. Two hosts: change the endpoints
# (computer2 listens on its address, computer1 connects to it) and run `--part NAME` on each.
extends: pbvs_base.yaml
name: pbvs_split
description: 6-RSS PBVS loop split over two computers (camera + AKF | plant + controller)

partitions:
  computer1: [camera, akf, base_pose]
  computer2: [reference, robot, ctrl, transformer]

link:
  zenoh:
    listen: {computer2: [tcp/127.0.0.1:7447]}
    connect: {computer1: [tcp/127.0.0.1:7447]}
    lease: 1 s
