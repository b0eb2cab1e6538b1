workspace: {map: row-wider.map}
robots: {r1: [0, 0]}
task: "true"
horizon: 1
