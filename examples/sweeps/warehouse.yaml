# The price of secrecy on MovingAI's warehouse-10-20-10-2-1 map (the task of
# examples/warehouse.yaml): hiding the final cells of the first 0-4 robots
# from an intruder who sees the column, the row or the very cell each robot
# enters (moves into the unobservable yard excepted). Run from the
# repository root:
#   opaqueplan sweep examples/sweeps/warehouse.yaml -o warehouse.parquet
name: price-of-secrecy-warehouse
scenarios: [../warehouse.yaml]
axes:
  security.secret: [0, 1, 2, 3, 4]
  observation.labels: [column, row, cell]
engine: search
time_limit: 300
