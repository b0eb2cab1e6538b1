# Two robots on the MovingAI warehouse-10-20-10-2-1 map (161x63, 5699 free
# cells): each picks at a shelf face and delivers; the intruder sees the
# column a robot enters and must not learn where r1 drops its load.
name: warehouse
workspace:
  map: maps/warehouse-10-20-10-2-1.map
observation:
  labels: column
  unobservable: [{box: [1, 1, 25, 3]}]
robots: {r1: [28, 7], r2: [58, 21]}
regions:
  shelf_a: [{box: [30, 7, 32, 7]}]
  shelf_b: [{box: [62, 22, 64, 22]}]
  pack: [{box: [20, 5, 21, 9]}]
  dock: [[68, 22]]
  hazard: [{box: [10, 20, 14, 24]}]
task: visit(shelf_a) & visit(shelf_b) & !visit(hazard) & final(pack) & final(dock)
security: {secret: [r1], hide: final}
horizon: 13
