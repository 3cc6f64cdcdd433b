<innerModel>
	<!-- A 500x500 mm differential robot with three RGBD cameras 120 degrees apart on its
	     rim, 900 mm high, tilted 0.15 rad down (the paper's Gualzru layout, mm and rad).
	     OAK-D depth aligned to its colour camera at 640x400: focal 466 px is nominal (~69 deg across);
	     the drivers carry the device's own intrinsics, and rc-calibrate fixes the poses. -->
	<transform id="world">
		<differentialrobot id="robot" port="10004">
			<!-- the base's body (what laserrgbd removes from the points and keeps free): 500 x 500 mm, 220 mm tall -->
			<plane id="body" nx="0" ny="0" nz="1" px="0" py="110" pz="0" size="500,220,500" collide="1" />
			<transform id="cam_front_pose" tx="0" ty="900" tz="150" ry="0">
				<transform id="cam_front_tilt" rx="0.15">
					<rgbd id="rgbd_front" width="640" height="400" focal="466" />
				</transform>
			</transform>
			<transform id="cam_right_pose" tx="129.9" ty="900" tz="-75" ry="2.0943951">
				<transform id="cam_right_tilt" rx="0.15">
					<rgbd id="rgbd_right" width="640" height="400" focal="466" />
				</transform>
			</transform>
			<transform id="cam_left_pose" tx="-129.9" ty="900" tz="-75" ry="-2.0943951">
				<transform id="cam_left_tilt" rx="0.15">
					<rgbd id="rgbd_left" width="640" height="400" focal="466" />
				</transform>
			</transform>
			<transform id="laser_pose" tx="0" ty="300" tz="200">
				<laser id="laser" min="100" max="80000" measures="361" angle="3.14159265" />
			</transform>
		</differentialrobot>
	</transform>
</innerModel>
