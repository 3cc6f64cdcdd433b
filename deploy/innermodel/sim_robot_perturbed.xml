<!-- CALIBRATION PRACTICE (deploy/calibrate.yaml): sim_robot.xml with its cameras' mounts deliberately off in height (-40, +35, -25 mm), tilt (+4, -3.5, +2 deg) and roll (-3, +2.5, +4 deg); the simulator keeps the true sim_robot.xml, laserrgbd and rc-calibrate read this copy. Restore it with `git checkout deploy/innermodel/sim_robot_perturbed.xml`.
     The simulated robot (sim_robot.xml): the paper's 500 x 500 x 220 mm base, three 120 x 120 degree depth cameras back to back on a mast, 900 mm up, tilted 0.45 rad down, 320 x 320 px. mm and rad. -->
<innerModel>
<transform id="world">
<differentialrobot id="robot">
<plane id="body" nx="0" ny="0" nz="1" px="0" py="110" pz="0" size="500,220,500" collide="1" />
<plane id="mast" nx="0" ny="0" nz="1" px="0" py="560" pz="0" size="80,680,80" collide="0" />
<transform id="rgbd_front_pose" tx="0.000" ty="900" tz="50.000" ry="0.000000000"><transform id="rgbd_front_tilt" rx="0.5198131700797732" ty="-40.0" rz="-0.05235987755982989"><rgbd id="rgbd_front" width="320" height="320" focal="92.376" /></transform></transform>
<transform id="rgbd_right_pose" tx="43.301" ty="900" tz="-25.000" ry="2.094395102"><transform id="rgbd_right_tilt" rx="0.38891347618019845" ty="35.0" rz="0.04363323129985824"><rgbd id="rgbd_right" width="320" height="320" focal="92.376" /></transform></transform>
<transform id="rgbd_left_pose" tx="-43.301" ty="900" tz="-25.000" ry="-2.094395102"><transform id="rgbd_left_tilt" rx="0.4849065850398866" ty="-25.0" rz="0.06981317007977318"><rgbd id="rgbd_left" width="320" height="320" focal="92.376" /></transform></transform>
</differentialrobot>
</transform>
</innerModel>
