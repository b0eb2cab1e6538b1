workspace: {grid: {rows: 2, cols: 2}}
robots: {r1: s1}
regions: {G: [s4]}
task: final(G)
weights: &w {t1: *w}
horizon: 2
