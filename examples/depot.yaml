# nav2's depot map (ROS map_server YAML + PGM, 604x307 pixels of 5 cm)
# coarsened to 1 m cells: 306 free cells. Robots and regions are given in
# metres in the map frame (x right, y up, origin at the lower-left pixel).
name: depot
workspace:
  ros_map: maps/depot.yaml
  cell_size: 1.0
observation:
  labels: column
robots:
  r1: {point: [3.5, 8.5]}
  r2: {point: [6.5, 2.5]}
  r3: {point: [28.5, 6.5]}
regions:
  office: [{rect: [1, 12, 3, 15]}]
  loading: [{rect: [9, 1, 13, 3]}]
  charger: [{rect: [28, 1, 30, 3]}]
  hazard: [{rect: [5, 5, 9, 7]}]
task: visit(loading) & !visit(hazard) & final(office) & final(charger)
security: {secret: [r1], hide: final}
horizon: 8
