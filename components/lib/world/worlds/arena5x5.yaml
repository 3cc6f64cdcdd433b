# The paper's 5 x 5 m arena (mm, rad; X right, Z forward, Y up; alpha clockwise seen from above).
# Three boxes make a U-shaped trap open towards the robot's start: the gap inside the U is
# 1000 mm wide, so a 500 mm robot driving forward gets stalled in it. A pole, a table and
# two people walking add the rest.
name: arena5x5
arena: {width: 5000, depth: 5000}
robot: {x: 0, z: -1500, alpha: 0}
shapes:
  - {type: box, x: 0, z: 1500, width: 1400, depth: 200, height: 800}       # the back of the U
  - {type: box, x: -600, z: 1000, width: 200, depth: 1000, height: 800}    # its left arm
  - {type: box, x: 600, z: 1000, width: 200, depth: 1000, height: 800}     # its right arm
  - {type: cylinder, x: 1700, z: -300, radius: 100, height: 1500}          # a pole
  - {type: table, x: -1600, z: -1300, alpha: 0.3, width: 1200, depth: 700}
people:
  count: 2
  speed: [500, 1200]
  region: [-2300, -2300, 2300, 2300]
  radius: 250
  height: 1700
  pause: [0, 3]
  seed: 1
goals: {count: 10, min_distance: 1500, seed: 1}
