name: mapf-random-32-32-10-k30-s5
workspace: {map: ../random-32-32-10.map}
observation: {labels: column}
robots: {from_scen: ../random-32-32-10-random-1.scen, count: 30, goals: true}
task: goals
security: {secret: [r1, r2, r3, r4, r5], hide: final}
collisions: avoid
horizon: 61
