# deploy/gualzru/robot.yaml's two-laptop split with simulated cameras and a simulated base (the
# simulator named `base`, on laptop2, in the paper's arena): the same fusers and navigator, no
# hardware. Two laptops (edit the addresses), or two network namespaces on one machine
# (tests/system/test_multihost.py). Shared memory is off: on one machine it would let the "laptops" exchange
# large messages through /dev/shm instead of the link. The secure profile, as the real robot's:
# `rc-deploy certs deploy/gualzru/sim.yaml` once (the test makes its own: --secure DIR).
robot: gualzru
secure: secure
hosts:
  laptop1: {router: tls/192.168.1.11:7447}
  laptop2: {router: tls/192.168.1.12:7447, links: [laptop1]}
status_every_s: 30
settings:
  InnerModelPath: sim_robot.xml
  World: arena5x5
  Zenoh.SharedMemory: false
components:
  - command: camerargbd-sim
    conf: conf/sim-cam-front.conf
    host: laptop1
    requires: [base]
  - command: camerargbd-sim
    conf: conf/sim-cam-left.conf
    host: laptop1
    requires: [base]
  - command: laserrgbd
    conf: conf/laserrgbd-1.conf
    host: laptop1
  - command: simulator
    conf: conf/sim-base.conf
    host: laptop2
  - command: camerargbd-sim
    conf: conf/sim-cam-right.conf
    host: laptop2
    requires: [base]
  - command: laserrgbd
    conf: conf/laserrgbd.conf
    host: laptop2
    requires: [laserrgbd-1]
  - command: navigator
    conf: conf/navigator.conf
    host: laptop2
    requires: [laserrgbd, base]
