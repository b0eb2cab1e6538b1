# The random-32-32-10 showcase with a stronger guarantee: r1 is hidden among
# at least 4 cells, one of them at least 6 cells away, by explanations that
# never enter the hazard and an intruder who knows the task.
name: random-32-32-10-k4
workspace:
  map: maps/random-32-32-10.map
observation:
  labels: column
  unobservable: [{box: [20, 12, 22, 16]}, {box: [4, 20, 6, 24]}]
robots: {from_scen: maps/random-32-32-10-even-10.scen, count: 3}
regions:
  pickup_a: [{box: [14, 2, 15, 3]}]
  pickup_b: [{box: [6, 14, 7, 15]}]
  inspect: [{box: [10, 24, 11, 25]}]
  hazard: [{box: [9, 3, 12, 4]}]
  dock: [[24, 9]]
  bay: [[9, 27]]
task: "(visit(pickup_a) | visit(pickup_b)) & visit(inspect) & !visit(hazard) & final(dock) & final(bay)"
security: {secret: [r1], k: 4, spread: 6, sensitive: [hazard], intruder: {knows_task: true}}
horizon: 16
