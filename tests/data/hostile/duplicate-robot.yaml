workspace: {grid: {rows: 4, cols: 4}}
robots: {r1: s1, r1: s16}
task: "true"
horizon: 2
