workspace: {grid: {rows: 2, cols: 2}}
robots: {r1: s1}
regions: {G: [s4]}
task: final(G)
horizon: 2
weights: {t1: .inf}
