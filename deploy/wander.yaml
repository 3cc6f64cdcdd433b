# The simulated robot of deploy/sim/robot.yaml with the scripted wander in the navigator's place (no
# mission, no browser scene): the load rc-sim-bench times (so its figures compare across versions)
# and the robot of the lockstep tests that need the base to move without a goal.
# `rc-launch deploy/wander.yaml` runs it live.
router: tcp/127.0.0.1:7447
status_every_s: 10
settings:
  World: arena5x5
  InnerModelPath: innermodel/sim_robot.xml
components:
  - {command: simulator, conf: conf/sim-simulator.conf}
  - {command: camerargbd-sim, conf: conf/sim-camera-front.conf}
  - {command: camerargbd-sim, conf: conf/sim-camera-right.conf}
  - {command: camerargbd-sim, conf: conf/sim-camera-left.conf}
  - {command: laserrgbd, conf: conf/sim-laserrgbd.conf}
  - {command: wander, conf: conf/sim-wander.conf}
