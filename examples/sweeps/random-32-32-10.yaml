# The price of secrecy on MovingAI's random-32-32-10 map: the extra cost of
# hiding the final cells of the first 0-6 of six robots, for an intruder who
# sees the column (or the row) each robot enters. The task and regions are
# those of examples/random-32-32-10.yaml; each seed draws the six robots at
# random from the .scen file's starts. Run from the repository root:
#   opaqueplan sweep examples/sweeps/random-32-32-10.yaml -o random.parquet
#   opaqueplan report random.parquet -o random-report
name: price-of-secrecy-random-32-32-10
scenarios:
  - {file: ../random-32-32-10.yaml, set: {horizon: auto, max_horizon: 40}}
axes:
  robots.count: [6]
  security.secret: [0, 1, 2, 3, 4, 5, 6]
  observation.labels: [column, row]
seeds: 5
engine: search
time_limit: 120
