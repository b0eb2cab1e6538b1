# A building as a graph: rooms and corridors are cells, doors are edges, and
# `coords` place the cells for pictures (x right, y down, as on grids). The
# intruder has a camera in each wing: it sees the wing a robot walks into.
name: building
workspace:
  graph:
    cells: [lobby, hall, lab, office, store, yard]
    edges: [[lobby, hall], [hall, lab], [hall, office], [lobby, office], [office, store], [lab, store], [store, yard]]
    coords: {lobby: [0, 0], hall: [2, 0], lab: [4, 0], office: [2, 2], store: [4, 2], yard: [6, 2]}
observation:
  labels: {zones: {west: [lobby, hall, office], east: [lab, store, yard]}}
robots: {r1: lobby, r2: yard}
regions: {A: [lab], B: [office], G: [store, yard]}
task: (visit(A) | visit(B)) & final(G)
security: {secret: [r1], hide: final}
horizon: 4
