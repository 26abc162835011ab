# A format-1 results file for tests/test_format1.py: the paper's grid over 2 s, recorded
# every 100 steps, and one extra case whose CTC gain makes the Euler step unstable. Run
# with --only (tests/data/format1/README.md): four grid cases and the one that diverges.
name: format1-plain
description: format-1 fixture, paper cases and one that diverges, 2 s

simulation:
  dt: 0.001                  # s
  duration: 2.0              # s
  record_every: 100          # steps: 21 recorded rows a case

grid:
  scenario: [nominal, disturbed]
  knc: [plain, neural]
  torque: [ctc, nnc, tnc]

cases:
  diverges-ctc:              # Kr dt = 5 > 2: the CTC loop (85) is unstable at this step
    scenario: nominal
    knc: plain
    torque: ctc
    controllers: {ctc: {Kr: [5000.0, 5000.0]}}
