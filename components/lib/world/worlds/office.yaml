# An office, 10 x 8 m (mm, rad): a partition wall with a door, two desks on legs with chairs
# (one a small box, the others four thin legs), a cabinet, a pillar and a step down (a pit).
name: office
arena: {width: 10000, depth: 8000}
robot: {x: -3500, z: -2800, alpha: 0}
shapes:
  # a partition along Z = 500 with a 1200 mm door between X = -1600 and X = -400
  - {type: wall, points: [[-5000, 500], [-1600, 500]], thickness: 100, height: 2000}
  - {type: wall, points: [[-400, 500], [2000, 500], [2000, 2000]], thickness: 100, height: 2000}
  # desk 1 and its chairs
  - {type: table, x: 2500, z: -2500, width: 1600, depth: 800, top_height: 740, top_thickness: 40, leg: 50}
  - {type: box, x: 2500, z: -1750, width: 450, depth: 450, height: 450}
  # a chair as four legs (a 450 x 450 mm seat at 450 mm is not an obstacle for the footprint)
  - {type: cylinder, x: 1350, z: -2700, radius: 15, height: 450}
  - {type: cylinder, x: 1350, z: -2300, radius: 15, height: 450}
  - {type: cylinder, x: 950, z: -2700, radius: 15, height: 450}
  - {type: cylinder, x: 950, z: -2300, radius: 15, height: 450}
  # desk 2, turned, in the room behind the partition
  - {type: table, x: -2800, z: 2600, alpha: 0.5, width: 1400, depth: 700}
  - {type: cylinder, x: -2200, z: 1800, radius: 15, height: 450}
  - {type: cylinder, x: -1800, z: 1800, radius: 15, height: 450}
  - {type: cylinder, x: -2200, z: 1400, radius: 15, height: 450}
  - {type: cylinder, x: -1800, z: 1400, radius: 15, height: 450}
  # a cabinet against the right wall, a pillar
  - {type: box, x: 4700, z: 1000, alpha: 0, width: 600, depth: 1200, height: 1800}
  - {type: cylinder, x: 0, z: -1000, radius: 200, height: 2500}
  # a step down near the far-right corner
  - {type: pit, x: 3800, z: 3200, alpha: 0, width: 2000, depth: 1200, pit_depth: 170}
people:
  count: 1
  speed: [500, 1000]
  region: [-4800, -3800, 1800, 300]
  seed: 3
goals:
  - [3000, -600]
  - [-1000, 2800]
  - [4000, -3000]
  - [-4000, 3300]
  - [1000, 3500]
