# 200 cases on MovingAI's random-32-32-10 map for the worker-scaling
# benchmark (benchmarks/sweep_workers.py): 6-10 robots (the first of the
# .scen file's starts), 0-3 of them secret, horizons 22-31, the task of
# examples/random-32-32-10.yaml, the search engine.
name: random-32-32-10-200
scenarios: [../../examples/random-32-32-10.yaml]
axes:
  robots.count: [6, 7, 8, 9, 10]
  security.secret: [0, 1, 2, 3]
  horizon: [22, 23, 24, 25, 26, 27, 28, 29, 30, 31]
engine: search
time_limit: 120
