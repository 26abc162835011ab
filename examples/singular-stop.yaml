# The robot starts 0.35 m ahead of the reference on its line, facing along it: in the
# robot frame x~ = -0.35 m, so k2 x~ + k3 = -0.1 < 0. As the reference catches up the
# term crosses zero and B0sigma (37) becomes singular; with on_singular: stop each case
# ends `singular`, its message giving the time and the value of k2 x~ + k3.
# The same start with on_singular: floor is singular-floor.yaml.
name: singular-stop
description: a start ahead of the reference, KNC crosses its singularity and stops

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
    on_singular: stop

grid:
  scenario: [nominal]
  knc: [plain, neural]
  torque: [ctc]
