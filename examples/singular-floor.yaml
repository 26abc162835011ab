# The start of singular-stop.yaml: 0.35 m ahead of the reference, so k2 x~ + k3 crosses
# zero within 0.3 s. With on_singular: floor, B0sigma^-1 divides by
# sign(k2 x~ + k3) max(|k2 x~ + k3|, 1e-3) on the singular steps (docs/model.md) and the cases
# go on to the end, `ok`.
name: singular-floor
description: the same start, KNC divides by a floored k2 x~ + k3 and goes on

simulation:
  dt: 0.001                  # s
  duration: 2.0              # s: the crossing comes within 0.3 s

trajectory:
  kind: line
  start: [0.0, 0.0]          # m
  velocity: [0.1, 0.05]      # m/s: heading atan2(0.05, 0.1) = 0.4636 rad

robot:
  q0: [0.3130, 0.1565, 0.4636]  # m, m, rad: 0.35 m ahead along the line

controllers:
  knc:
    on_singular: floor

grid:
  scenario: [nominal]
  knc: [plain, neural]
  torque: [ctc]
