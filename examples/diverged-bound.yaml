# Three cases meet a divergence bound far below their speeds and end `diverged`, with the
# time and |v| in their message; the fourth, with the paper's bound, finishes `ok`.
# `panc run examples/diverged-bound.yaml` exits 1 and names the three on stderr.
name: diverged-bound
description: divergence_bound of 0.05 m/s, rad/s, met within the first second

simulation:
  dt: 0.001                  # s
  duration: 1.0              # s: the cases diverge long before
  divergence_bound: 0.05     # |v_l| or |omega_a| above this ends the case

grid:
  scenario: [nominal]
  knc: [plain]
  torque: [ctc, nnc, tnc]

cases:
  bounded-ctc:               # the same as nominal-plain-ctc, with the paper's bound
    scenario: nominal
    knc: plain
    torque: ctc
    simulation: {divergence_bound: 1000.0}
