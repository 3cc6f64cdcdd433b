# The simulated robot with 640x480 cameras asked for 30 Hz (`rc-launch deploy/sim640.yaml`): the
# measurement of the top README's table. deploy/innermodel/robot3cams.xml has the same three camera
# nodes as sim_robot.xml at 640x480 px, focal 525 px. No browser scene.
router: tcp/127.0.0.1:7447
status_every_s: 10
settings:
  World: arena5x5
  InnerModelPath: innermodel/robot3cams.xml
components:
  - {command: simulator, conf: conf/sim-simulator.conf}
  - {command: camerargbd-sim, conf: conf/sim-camera-front.conf, set: {Period: 33}}
  - {command: camerargbd-sim, conf: conf/sim-camera-right.conf, set: {Period: 33}}
  - {command: camerargbd-sim, conf: conf/sim-camera-left.conf, set: {Period: 33}}
  - {command: laserrgbd, conf: conf/sim-laserrgbd.conf}
  - {command: wander, conf: conf/sim-wander.conf}
