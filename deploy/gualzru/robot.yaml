# The paper's robot (Gualzru) on two laptops, as in the paper: laptop1 captures two RGBD cameras
# (front, left) and fuses them; laptop2 captures the third (right), fuses it with laptop1's scan
# (hierarchical fusion: only scans cross the network, ~80 kB/s, never depth), drives the Create 2
# base and runs the navigator. Each laptop runs a Zenoh router; laptop2's links to laptop1's; every
# component is a client of its own laptop's router.
#   laptop1$ rc-deploy up deploy/gualzru/robot.yaml --host laptop1
#   laptop2$ rc-deploy up deploy/gualzru/robot.yaml --host laptop2
#   anywhere$ rc-deploy status deploy/gualzru/robot.yaml
# Edit the two routers' addresses to your laptops' (a wired link or a private Wi-Fi); set up chrony
# between them (deploy/README.md: motion compensation compares stamps from both). The bus is the
# secure profile (TLS, passwords, access control at both routers): make its credentials once with
# `rc-deploy certs deploy/gualzru/robot.yaml` and copy the folder to both laptops (deploy/README.md).
# deploy/gualzru/sim.yaml is the same split with simulated cameras and base (no hardware).
robot: gualzru
secure: secure
hosts:
  laptop1: {router: tls/192.168.1.11:7447}
  laptop2: {router: tls/192.168.1.12:7447, links: [laptop1]}
status_every_s: 30
settings:
  InnerModelPath: innermodel.xml
components:
  # laptop1: two cameras and their fuser
  - command: camerargbd-depthai
    conf: conf/cam-front.conf
    host: laptop1
  - command: camerargbd-depthai
    conf: conf/cam-left.conf
    host: laptop1
  - command: laserrgbd
    conf: conf/laserrgbd-1.conf
    host: laptop1
  # laptop2: the base, the third camera, the robot's laser, the navigator
  - command: differentialrobot-serial
    conf: conf/base.conf
    host: laptop2
  - command: camerargbd-depthai
    conf: conf/cam-right.conf
    host: laptop2
  - command: laserrgbd
    conf: conf/laserrgbd.conf
    host: laptop2
    requires: [laserrgbd-1]
  - command: navigator
    conf: conf/navigator.conf
    host: laptop2
    requires: [laserrgbd, base]
