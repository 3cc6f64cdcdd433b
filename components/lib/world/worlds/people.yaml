# An open 8 x 8 m room with six people walking between random points (mm, rad).
name: people
arena: {width: 8000, depth: 8000}
robot: {x: 0, z: -3000, alpha: 0}
shapes: []
people:
  count: 6
  speed: [500, 1200]
  region: [-3700, -3700, 3700, 3700]
  radius: 250
  height: 1700
  pause: [0, 2]
  seed: 7
goals: {count: 10, min_distance: 2500, region: [-3500, -3500, 3500, 3500], seed: 2}
