# The main job on one machine (`bash deploy/main`): the simulated robot end to end, no hardware.
# The simulator (arena5x5, two people), its three cameras as their own processes, laserrgbd
# fusing them, the navigator (R-ORM) driving the base to the random goals the mission gives it
# (the mission also corrects the odometry from the ground truth, as a localiser would), and the
# live browser scene of sim-viewer (http://127.0.0.1:8080; a click on the floor sends a goal).
# rc-launch runs a Zenoh router on loopback and every component connects to it. Drive by hand
# instead: remove the navigator and mission entries and run `rc-teleop --connect tcp/127.0.0.1:7447`.
# The same file is the robot of lockstep runs (`Lockstep.from_deployment`, rc-experiment,
# rc-sim-bench with the wander in the navigator's place); the replayed real recordings are
# deploy/replay.yaml.
router: tcp/127.0.0.1:7447
status_every_s: 10
settings:                                 # stated once, for every component that declares the key
  World: arena5x5                         # the paper's 5x5 m arena with its U of boxes, two people
  InnerModelPath: innermodel/sim_robot.xml
components:                               # in start order; stopped in reverse order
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
  - command: navigator
    conf: conf/sim-navigator.conf
  - command: mission
    conf: conf/sim-mission.conf
  - command: sim-viewer
    conf: conf/sim-viewer.conf
    lockstep: false                       # a web server: not part of lockstep runs
