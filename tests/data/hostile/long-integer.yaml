workspace: {grid: {rows: 2, cols: 2}}
robots: {r1: s1}
regions: {G: [s4]}
task: final(G)
horizon: 123456789012345678901234567890
