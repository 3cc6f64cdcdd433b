# A calibration room, 6 x 6 m (mm, rad; X right, Z forward, Y up; alpha clockwise seen from above): the
# robot in the middle, boxes turned at different angles and poles all around it 1.4-2.6 m away, so
# that every pair of neighbouring cameras shares surfaces facing several ways (one flat wall alone
# leaves the slide along it unknown). What a user builds with a few cardboard boxes for rc-calibrate.
name: calibration
arena: {width: 6000, depth: 6000}
robot: {x: 0, z: 0, alpha: 0}
shapes:
  - {type: box, x: 0, z: 2200, alpha: 0.5, width: 600, depth: 400, height: 1200}
  - {type: box, x: 1100, z: 1900, alpha: -0.4, width: 500, depth: 500, height: 900}
  - {type: box, x: 1900, z: 1000, alpha: 0.9, width: 700, depth: 300, height: 1100}
  - {type: box, x: -1100, z: 1900, alpha: 0.3, width: 500, depth: 500, height: 1000}
  - {type: box, x: -1900, z: 1000, alpha: -0.8, width: 700, depth: 300, height: 1300}
  - {type: box, x: 2000, z: -1200, alpha: 0.2, width: 600, depth: 600, height: 1000}
  - {type: box, x: -1500, z: -1800, alpha: 1.1, width: 800, depth: 300, height: 1200}
  - {type: box, x: 300, z: -2300, alpha: -0.3, width: 600, depth: 400, height: 900}
  - {type: cylinder, x: 600, z: 1500, radius: 120, height: 1600}
  # more in the front cameras' overlaps (bearings 13-32 degrees either side)
  - {type: box, x: 800, z: 2500, alpha: 0.7, width: 400, depth: 400, height: 1400}
  - {type: box, x: -800, z: 2500, alpha: -0.7, width: 400, depth: 400, height: 1400}
  - {type: cylinder, x: 900, z: 1650, radius: 80, height: 1600}
  - {type: cylinder, x: -900, z: 1650, radius: 80, height: 1600}
  - {type: cylinder, x: -600, z: 1500, radius: 120, height: 1600}
  - {type: cylinder, x: 1500, z: 500, radius: 150, height: 1600}
  - {type: cylinder, x: -1500, z: 400, radius: 150, height: 1600}
  - {type: cylinder, x: 1300, z: -1900, radius: 100, height: 1600}
  - {type: cylinder, x: -2200, z: -600, radius: 100, height: 1600}
goals: {count: 4, min_distance: 1000, seed: 1}
