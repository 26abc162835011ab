# A format-1 study results file for tests/test_format1.py: two cases in two drawn
# worlds over 2 s, recorded every 100 steps, keeping e and tau, gzip.
name: format1-study
description: format-1 fixture, a study of two cases in two worlds, 2 s

simulation:
  dt: 0.001                  # s
  duration: 2.0              # s
  record_every: 100          # steps: 21 recorded rows a case

results: {compression: gzip}

grid:
  scenario: [disturbed]
  knc: [neural]
  torque: [ctc, tnc]

study:
  samples: 2
  seed: 2026
  vary:
    robot.mass: {uniform: {low: 20.0, high: 26.0}}   # kg
  store: [e, tau]
