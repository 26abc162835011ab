# Torque gains 1e5 times too large for the 1 ms Euler step: every state grows by orders of
# magnitude a step until it overflows, and each case ends `diverged` with the time and
# the states that are no longer finite (the bound is set out of reach so that the
# non-finite check is the one that fires; on_singular: floor so that KNC does not stop
# the case first).
name: diverged-gains
description: unstable torque gains, cases overflow to inf and NaN

simulation:
  dt: 0.001                  # s
  duration: 1.0              # s
  divergence_bound: 1.0e+300 # out of reach: only NaN or inf stops a case

controllers:
  knc:
    on_singular: floor
  ctc:
    Kr: [100000.0, 100000.0]   # 1/s, paper 5
  nnc:
    Kv: [100000.0, 100000.0]   # paper 45, 25
  tnc:
    Ks: [100000.0, 100000.0]   # paper 20, 12

grid:
  scenario: [nominal]
  knc: [plain]
  torque: [ctc, nnc, tnc]
