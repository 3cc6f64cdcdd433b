<!-- The simulated robot of the main job and of rc-experiment: the paper's 500 x 500 x 220 mm differential base (its
     body, the collide plane) with a thin mast (80 x 80 mm, to 900 mm, not part of the body: it stands inside the
     footprint) and three wide depth cameras back to back on the mast, 120 degrees apart, 50 mm from the centre,
     900 mm up, tilted 0.45 rad down: together they see
     all around the robot (rc-coverage deploy/innermodel/sim_robot.xml: the floor from at most 150 mm beyond the
     footprint's edge in every direction, counting the body as an occluder; components/laserrgbd/README.md).
     Each camera has the optics of a wide-field time-of-flight camera, the Azure Kinect DK's depth camera in its
     WFOV mode (datasheet: 120 x 120 degrees), at 320 x 320 px (focal 92.376 px; experiments render 160 x 160).
     The body (the collide planes) is what laserrgbd removes from the points and the simulated cameras render.
     mm and rad. -->
<innerModel>
<transform id="world">
<differentialrobot id="robot">
<plane id="body" nx="0" ny="0" nz="1" px="0" py="110" pz="0" size="500,220,500" collide="1" />
<plane id="mast" nx="0" ny="0" nz="1" px="0" py="560" pz="0" size="80,680,80" collide="0" />
<transform id="rgbd_front_pose" tx="0.000" ty="900" tz="50.000" ry="0.000000000"><transform id="rgbd_front_tilt" rx="0.45"><rgbd id="rgbd_front" width="320" height="320" focal="92.376" /></transform></transform>
<transform id="rgbd_right_pose" tx="43.301" ty="900" tz="-25.000" ry="2.094395102"><transform id="rgbd_right_tilt" rx="0.45"><rgbd id="rgbd_right" width="320" height="320" focal="92.376" /></transform></transform>
<transform id="rgbd_left_pose" tx="-43.301" ty="900" tz="-25.000" ry="-2.094395102"><transform id="rgbd_left_tilt" rx="0.45"><rgbd id="rgbd_left" width="320" height="320" focal="92.376" /></transform></transform>
</differentialrobot>
</transform>
</innerModel>
