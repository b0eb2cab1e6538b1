# The price of stronger secrecy on MovingAI's random-32-32-10 map: 1-3 of the
# three robots of examples/random-32-32-10.yaml secret, each hidden among at
# least k cells (k-anonymity) with some cell of its estimate at least
# `spread` cells from the true one (spread 1: any other cell), horizon 16.
# Run from the repository root:
#   opaqueplan sweep examples/sweeps/random-32-32-10-k.yaml -o k.parquet
#   opaqueplan report k.parquet -o k-report
name: k-and-spread-random-32-32-10
scenarios:
  - {file: ../random-32-32-10.yaml, set: {horizon: 16}}
axes:
  security.secret: [1, 2, 3]
  security.k: [2, 3, 4, 5]
  security.spread: [1, 4, 8]
engine: search
time_limit: 300
