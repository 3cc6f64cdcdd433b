# Calibration practice on the simulated robot, no hardware: the simulator and its three cameras render the
# TRUE robot (innermodel/sim_robot.xml) while laserrgbd reads a deliberately mis-calibrated copy
# (innermodel/sim_robot_perturbed.xml: mounts off by 25-40 mm in height, 2-4 degrees in tilt and roll), so
# its scan is wrong: walls bent, the floor seen as obstacles. Then:
#   rc-launch deploy/calibrate.yaml
#   rc-calibrate deploy/conf/calibrate-laserrgbd.conf --connect tcp/127.0.0.1:7447     # http://127.0.0.1:8081
# level the cameras from the floor (Automatic > Level from the floor > Accept), Save: laserrgbd reloads
# the file and the scan snaps back (sim-viewer on http://127.0.0.1:8080 shows it in the world). Save
# rewrites sim_robot_perturbed.xml (a timestamped .bak beside it); `git checkout` restores the exercise.
router: tcp/127.0.0.1:7447
status_every_s: 10
settings:
  World: arena5x5
components:                # the true robot for the world's side; laserrgbd's .conf names the perturbed copy
  - {command: simulator, conf: conf/sim-simulator.conf, set: {InnerModelPath: innermodel/sim_robot.xml}}
  - {command: camerargbd-sim, conf: conf/sim-camera-front.conf, set: {InnerModelPath: innermodel/sim_robot.xml}}
  - {command: camerargbd-sim, conf: conf/sim-camera-right.conf, set: {InnerModelPath: innermodel/sim_robot.xml}}
  - {command: camerargbd-sim, conf: conf/sim-camera-left.conf, set: {InnerModelPath: innermodel/sim_robot.xml}}
  - {command: laserrgbd, conf: conf/calibrate-laserrgbd.conf}
  - {command: sim-viewer, conf: conf/sim-viewer.conf, lockstep: false, set: {InnerModelPath: innermodel/sim_robot.xml}}
