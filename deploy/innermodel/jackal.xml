<!-- A Jackal-sized differential base for the BARN benchmark (rc-experiment barn:N): Clearpath Jackal's 508 mm long x
     430 mm wide x 250 mm body (the collide plane), with a thin mast (60 x 60 mm, to 600 mm, inside the footprint: not
     part of the body) carrying three wide depth cameras back to back, 120 degrees apart, 40 mm from the centre,
     600 mm up, tilted 0.55 rad down, with the sim robot's optics (the Azure Kinect DK's depth camera in WFOV mode,
     120 x 120 degrees, 320 x 320 px; experiments render 160 x 160). Designed with rc-coverage
     (rc-coverage deploy/innermodel/jackal.xml): no blind sector, the floor seen from close beyond the footprint's
     edge all round (components/laserrgbd/README.md, "What the shipped robots see"). BARN's obstacles are 1 m tall
     cylinders: the cameras see them at every height up to MaxHeight. mm and rad. -->
<innerModel>
<transform id="world">
<differentialrobot id="robot">
<plane id="body" nx="0" ny="0" nz="1" px="0" py="125" pz="0" size="430,250,508" collide="1" />
<plane id="mast" nx="0" ny="0" nz="1" px="0" py="425" pz="0" size="60,350,60" collide="0" />
<transform id="rgbd_front_pose" tx="0.000" ty="600" tz="40.000" ry="0.000000000"><transform id="rgbd_front_tilt" rx="0.55"><rgbd id="rgbd_front" width="320" height="320" focal="92.376" /></transform></transform>
<transform id="rgbd_right_pose" tx="34.641" ty="600" tz="-20.000" ry="2.094395102"><transform id="rgbd_right_tilt" rx="0.55"><rgbd id="rgbd_right" width="320" height="320" focal="92.376" /></transform></transform>
<transform id="rgbd_left_pose" tx="-34.641" ty="600" tz="-20.000" ry="-2.094395102"><transform id="rgbd_left_tilt" rx="0.55"><rgbd id="rgbd_left" width="320" height="320" focal="92.376" /></transform></transform>
</differentialrobot>
</transform>
</innerModel>
