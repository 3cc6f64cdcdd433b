# The replayed robot (`rc-launch deploy/replay.yaml`): two real Kinect recordings replayed as
# the front and right cameras of deploy/innermodel/robot3cams.xml, a real SICK log as its
# laser, and laserrgbd fusing them all (cameras found by discovery). rc-launch runs a Zenoh
# router on loopback and every component connects to it.
router: tcp/127.0.0.1:7447
status_every_s: 5
components:
  - command: laser-replay
    conf: conf/laser-replay.conf
  - command: camerargbd-replay
    conf: conf/camerargbd-replay-five-people.conf
  - command: camerargbd-replay
    conf: conf/camerargbd-replay-office.conf
  - command: laserrgbd
    conf: conf/laserrgbd.conf
