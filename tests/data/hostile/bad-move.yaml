workspace: {grid: {rows: 2, cols: 2}}
robots: {r1: s1}
regions: {G: [s4]}
task: final(G)
horizon: 2
observation: {labels: per_transition, per_transition: {'s1 -> s4': e1}}
