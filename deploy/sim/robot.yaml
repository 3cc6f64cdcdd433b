# The main job on one machine (`bash deploy/main`): the simulated robot end to end, no hardware.
# The simulator (arena5x5, two people), its three cameras as their own processes, laserrgbd
# fusing them, the navigator (R-ORM) driving the base to the random goals the mission gives it
# (the mission also corrects the odometry from the ground truth, as a localiser would), the live
# browser scene of sim-viewer (http://127.0.0.1:8080; a click on the floor sends a goal) and the
# calibration panel (http://127.0.0.1:8081, live on laserrgbd's cameras).
# `rc-deploy up` (bash deploy/main) runs a Zenoh router on loopback and every component connects to
# it; the robot's name `sim` is the Zenoh namespace of every session, so tools name it:
# `rc-teleop --robot sim --connect tcp/127.0.0.1:7447 --no-scouting`, `rc-deploy status deploy/sim/robot.yaml`,
# `rc-estop --robot sim --connect tcp/127.0.0.1:7447`. Drive by hand instead of the navigator: remove
# the navigator and mission entries (teleop takes the base over the navigator in any case).
# One component by hand, as the supervisor runs it: `deploy/run laserrgbd` (deploy/run --help).
# ROS 2 (nav2, RViz on rmw_zenoh) sees it with `bash deploy/main --with ros2-bridge` (components/ros2_bridge/README.md).
# The same file is the robot of lockstep runs (`Lockstep.from_deployment`, rc-experiment,
# rc-sim-bench with the wander in the navigator's place); the replayed real recordings are
# deploy/replay.yaml.
robot: sim
router: tcp/127.0.0.1:7447
status_every_s: 10
settings:                                 # stated once, for every component that declares the key
  World: arena5x5                         # the paper's 5x5 m arena with its U of boxes, two people
  InnerModelPath: ../innermodel/sim_robot.xml
components:                               # in start order; stopped in reverse order
  - command: simulator
    conf: ../conf/sim-simulator.conf
  - command: camerargbd-sim
    conf: ../conf/sim-camera-front.conf
    requires: [simulator]
  - command: camerargbd-sim
    conf: ../conf/sim-camera-right.conf
    requires: [simulator]
  - command: camerargbd-sim
    conf: ../conf/sim-camera-left.conf
    requires: [simulator]
  - command: laserrgbd
    conf: ../conf/sim-laserrgbd.conf
    requires: [simulator]
  - command: navigator
    conf: ../conf/sim-navigator.conf
    requires: [laserrgbd, simulator]
  - command: mission
    conf: ../conf/sim-mission.conf
    requires: [navigator]
  - command: sim-viewer
    conf: ../conf/sim-viewer.conf
    lockstep: false                       # a web server: not part of lockstep runs
  - command: ros2-bridge                  # ROS 2 (rmw_zenoh) sees the robot: bash deploy/main --with ros2-bridge
    conf: ../conf/sim-ros2-bridge.conf
    requires: [laserrgbd, simulator]
    optional: true
  - tool: rc-calibrate                    # the calibration panel, live on laserrgbd's cameras
    name: calibration
    args: [../conf/sim-laserrgbd.conf, --deployment, robot.yaml, --laserrgbd, laserrgbd, --port, "8081"]
    requires: [laserrgbd]
