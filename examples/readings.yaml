# Which of the paper's results hang on how panc reads it? docs/model.md had to choose
# where the paper is silent or contradicts itself; each choice below is selectable, and
# this study runs the twelve cases of section 4 under every combination of them:
#   - the velocity sensors see the kinematic disturbance d_v, or not;
#   - the KNC network's centres on the diagonal, or on a 5 x 5 grid;
#   - the KNC network's centres over [-1, 1], or over [-2, 2];
#   - v(0) = 0, or the reference's own velocity at t = 0;
#   - theta_r from (21)'s formula, or integrated from the printed theta_r(0) = pi/6;
#   - the KNC law (56) with the sign that makes V1' <= 0, or with the sign as printed.
# Point 0 (the first value of each) is panc's default reading, the paper run. One world
# per point: nothing is drawn. 2^6 = 64 points x 12 cases = 768 runs of T = 40 pi s.
# `panc claims RESULTS` gives each claim of docs/claims.md per point.
name: readings
description: the twelve cases under every combination of six readings of the paper

grid:
  scenario: [nominal, disturbed]
  knc: [plain, neural]
  torque: [ctc, nnc, tnc]

study:
  sweep:
    disturbance.sensors_see_disturbance: [true, false]
    controllers.knc.network.layout: [diagonal, grid]
    controllers.knc.network.range: [[-1.0, 1.0], [-2.0, 2.0]]
    robot.v0: [[0.0, 0.0], reference]
    trajectory.theta_r: [formula, integrated]
    controllers.knc.law: [lyapunov, as_printed]
  store: [e, H_hat]
