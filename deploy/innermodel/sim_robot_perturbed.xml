<!-- CALIBRATION PRACTICE (deploy/calibrate.yaml): sim_robot.xml with its cameras' mounts deliberately off in height (-40, +35, -25 mm), tilt (+4, -3.5, +2 deg) and roll (-3, +2.5, +4 deg); the simulator keeps the true sim_robot.xml, laserrgbd and rc-calibrate read this copy. Restore it with `git checkout deploy/innermodel/sim_robot_perturbed.xml`.
     The simulated robot of the main job: a 500x500 mm differential base with three RGBD cameras 120 degrees apart on its rim (150 mm from the centre), 900 mm high, tilted 0.15 rad down, 320x240 px (focal 262.5 px: a Kinect field of view). mm and rad. --><innerModel>
<transform id="world">
<differentialrobot id="robot">
<transform id="rgbd_front_pose" tx="0.000" ty="900" tz="150.000" ry="0.000000000"><transform id="rgbd_front_tilt" rx="0.2198131700797732" ty="-40.0" rz="-0.05235987755982989"><rgbd id="rgbd_front" width="320" height="240" focal="262.5000"/></transform></transform>
<transform id="rgbd_right_pose" tx="129.904" ty="900" tz="-75.000" ry="2.094395102"><transform id="rgbd_right_tilt" rx="0.08891347618019846" ty="35.0" rz="0.04363323129985824"><rgbd id="rgbd_right" width="320" height="240" focal="262.5000"/></transform></transform>
<transform id="rgbd_left_pose" tx="-129.904" ty="900" tz="-75.000" ry="-2.094395102"><transform id="rgbd_left_tilt" rx="0.18490658503988658" ty="-25.0" rz="0.06981317007977318"><rgbd id="rgbd_left" width="320" height="240" focal="262.5000"/></transform></transform>
</differentialrobot>
</transform>
</innerModel>