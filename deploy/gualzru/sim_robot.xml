<!-- The paper's Gualzru layout in the simulator (deploy/gualzru/sim.yaml): a 500 x 500 x 220 mm differential base
     (its body, the collide plane) with three narrow RGBD cameras 120 degrees apart on its rim (150 mm from the
     centre), 900 mm up, tilted 0.15 rad down, 320 x 240 px (focal 262.5 px: a Kinect's 63 x 49 degrees). They leave
     three blind sectors of about 57 degrees and see the floor nowhere closer than about 1.3 m beyond the footprint's
     edge (rc-coverage deploy/gualzru/sim_robot.xml; deploy/gualzru/README.md says what the navigator does there).
     The shipped simulated robot (deploy/innermodel/sim_robot.xml) sees all around instead. mm and rad. -->
<innerModel>
<transform id="world">
<differentialrobot id="robot">
<plane id="body" nx="0" ny="0" nz="1" px="0" py="110" pz="0" size="500,220,500" collide="1" />
<transform id="rgbd_front_pose" tx="0.000" ty="900" tz="150.000" ry="0.000000000"><transform id="rgbd_front_tilt" rx="0.15"><rgbd id="rgbd_front" width="320" height="240" focal="262.5000" /></transform></transform>
<transform id="rgbd_right_pose" tx="129.904" ty="900" tz="-75.000" ry="2.094395102"><transform id="rgbd_right_tilt" rx="0.15"><rgbd id="rgbd_right" width="320" height="240" focal="262.5000" /></transform></transform>
<transform id="rgbd_left_pose" tx="-129.904" ty="900" tz="-75.000" ry="-2.094395102"><transform id="rgbd_left_tilt" rx="0.15"><rgbd id="rgbd_left" width="320" height="240" focal="262.5000" /></transform></transform>
</differentialrobot>
</transform>
</innerModel>
