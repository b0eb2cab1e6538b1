name: mapf-warehouse-k40
workspace: {map: ../warehouse-10-20-10-2-1.map}
observation: {labels: column}
robots: {from_scen: ../warehouse-10-20-10-2-1-random-1.scen, count: 40, goals: true}
task: goals
collisions: avoid
horizon: 182
