name: mapf-maze-k4
workspace: {map: ../maze-32-32-2.map}
observation: {labels: column}
robots: {from_scen: ../maze-32-32-2-even-10.scen, count: 4, goals: true}
task: goals
collisions: avoid
horizon: 109
