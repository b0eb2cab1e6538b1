workspace: {map: body-longer.map}
robots: {r1: [0, 0]}
task: "true"
horizon: 1
