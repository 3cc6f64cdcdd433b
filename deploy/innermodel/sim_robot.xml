<!-- The simulated robot of the main job: a 500x500 mm differential base with three RGBD cameras 120 degrees apart on its rim (150 mm from the centre), 900 mm high, tilted 0.15 rad down, 320x240 px (focal 262.5 px: a Kinect field of view). mm and rad. -->
<innerModel>
<transform id="world">
<differentialrobot id="robot">
<transform id="rgbd_front_pose" tx="0.000" ty="900" tz="150.000" ry="0.000000000"><transform id="rgbd_front_tilt" rx="0.15"><rgbd id="rgbd_front" width="320" height="240" focal="262.5000" /></transform></transform>
<transform id="rgbd_right_pose" tx="129.904" ty="900" tz="-75.000" ry="2.094395102"><transform id="rgbd_right_tilt" rx="0.15"><rgbd id="rgbd_right" width="320" height="240" focal="262.5000" /></transform></transform>
<transform id="rgbd_left_pose" tx="-129.904" ty="900" tz="-75.000" ry="-2.094395102"><transform id="rgbd_left_tilt" rx="0.15"><rgbd id="rgbd_left" width="320" height="240" focal="262.5000" /></transform></transform>
</differentialrobot>
</transform>
</innerModel>
