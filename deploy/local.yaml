# The main job on one machine (`bash deploy/main`): the simulated robot end to end, no hardware.
# The simulator (arena5x5, two people), its three cameras as their own processes, laserrgbd
# fusing them, the scripted wander driving the base, and the live browser scene of sim-viewer
# (http://127.0.0.1:8080). Drive by hand instead: remove the wander entry and run
# `rc-teleop --connect tcp/127.0.0.1:7447`. The launcher runs a Zenoh router on loopback.
# The replayed real recordings are deploy/replay.yaml.
router: tcp/127.0.0.1:7447
status_every_s: 10
components:
  - command: simulator
    conf: conf/sim-simulator.conf
  - command: camerargbd-sim
    conf: conf/sim-camera-front.conf
  - command: camerargbd-sim
    conf: conf/sim-camera-right.conf
  - command: camerargbd-sim
    conf: conf/sim-camera-left.conf
  - command: laserrgbd
    conf: conf/sim-laserrgbd.conf
  - command: wander
    conf: conf/sim-wander.conf
  - command: sim-viewer
    conf: conf/sim-viewer.conf
