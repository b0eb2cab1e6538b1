name: mapf-warehouse-k30-s5
workspace: {map: ../warehouse-10-20-10-2-1.map}
observation: {labels: column}
robots: {from_scen: ../warehouse-10-20-10-2-1-random-1.scen, count: 30, goals: true}
task: goals
security: {secret: [r1, r2, r3, r4, r5], hide: final}
collisions: avoid
horizon: 182
