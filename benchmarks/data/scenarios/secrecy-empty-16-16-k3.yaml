name: secrecy-empty-16-16-k3
workspace:
  map: ../empty-16-16.map
observation:
  labels: column
  unobservable: [[7, 0], [5, 1], [11, 2], [0, 5], [3, 6], [12, 7], [9, 9], [7, 10], [7, 11], [12, 12]]
robots: {r1: [13, 1], r2: [10, 8], r3: [13, 0], r4: [14, 4], r5: [11, 9], r6: [8, 7]}
regions:
  A: [[15, 7], [12, 9]]
  B: [[6, 5], [6, 9]]
  C: [[7, 1], [9, 6]]
  D: [[14, 0], [10, 5]]
  E: [[6, 0]]
  F: [[14, 7]]
task: "(visit(A) | visit(B)) & visit(C) & !visit(D) & final(E) & final(F)"
security: {secret: [r1, r2], hide: final, k: 3}
horizon: 16
