<!-- A robot whose cameras overlap, to show (and test) the alignment of overlapping cameras: a 500x500 mm
     differential base with three 640x480 RGBD cameras (focal 525 px: 63 degrees wide) fanned 45 degrees
     apart at the front (18 degrees, ~29 %, of each neighbour's view shared), 900 mm high, tilted 0.15 rad
     down, and a fourth looking back that overlaps none (it can be levelled from the floor, not aligned).
     mm and rad. -->
<innerModel>
	<transform id="world">
		<differentialrobot id="robot">
			<transform id="rgbd_front_pose" tx="0" ty="900" tz="200" ry="0">
				<transform id="rgbd_front_tilt" rx="0.15">
					<rgbd id="rgbd_front" width="640" height="480" focal="525" />
				</transform>
			</transform>
			<transform id="rgbd_fright_pose" tx="141.4" ty="900" tz="141.4" ry="0.785398163">
				<transform id="rgbd_fright_tilt" rx="0.15">
					<rgbd id="rgbd_fright" width="640" height="480" focal="525" />
				</transform>
			</transform>
			<transform id="rgbd_fleft_pose" tx="-141.4" ty="900" tz="141.4" ry="-0.785398163">
				<transform id="rgbd_fleft_tilt" rx="0.15">
					<rgbd id="rgbd_fleft" width="640" height="480" focal="525" />
				</transform>
			</transform>
			<transform id="rgbd_back_pose" tx="0" ty="900" tz="-200" ry="3.141592654">
				<transform id="rgbd_back_tilt" rx="0.15">
					<rgbd id="rgbd_back" width="640" height="480" focal="525" />
				</transform>
			</transform>
		</differentialrobot>
	</transform>
</innerModel>
