workspace: {grid: {rows: 2, cols: 2}}
robots: {r1: s1}
regions: {G: [{rect: [0, 0, .nan, 1]}]}
task: final(G)
horizon: 2
