workspace: {grid: {rows: 2, cols: 2}}
robots: {r1: s1}
regions: {G: [{box: [1, 1, 1000000000000000, 1000000000000000]}]}
task: final(G)
horizon: 2
