# How robust are the paper's results? Its twelve cases (section 4, every parameter at
# the paper's value) in 200 Monte Carlo worlds. Each world draws, once for all twelve
# cases (docs/studies.md):
#   - the start pose, within 0.2 m and 0.3 rad of the paper's q0 = (0.2, -0.3, pi/3);
#   - the kinematic disturbance (80): its offset and amplitude, within 20 % and 50 %;
#   - the Coulomb friction (81), within a third of 1.5;
#   - the plant's mass and inertia, within 10 % of (22.9644, 0.4732). CTC keeps the
#     paper's model (controllers.ctc.H_bar), so its model is wrong by as much; NNC and
#     TNC learn theirs.
# 12 x 200 = 2,400 runs of T = 40 pi s. `panc validate examples/robustness.yaml` tells
# its size; `--set study.samples=20` makes a shorter study of the first 20 worlds.
name: robustness
description: the paper's twelve cases in 200 worlds of start, disturbance, friction and plant

grid:
  scenario: [nominal, disturbed]
  knc: [plain, neural]
  torque: [ctc, nnc, tnc]

study:
  samples: 200
  seed: 2026
  vary:
    robot.q0: {uniform: {low: [0.0, -0.5, 0.747], high: [0.4, -0.1, 1.347]}}  # m, m, rad
    disturbance.d_v.offset: {uniform: {low: [0.4, 0.64], high: [0.6, 0.96]}}   # m/s, rad/s
    disturbance.d_v.amplitude: {uniform: {low: 0.05, high: 0.15}}             # m/s, rad/s
    disturbance.f_s: {uniform: {low: 1.0, high: 2.0}}                         # N, N m
    robot.mass: {uniform: {low: 20.668, high: 25.261}}                        # kg, +-10 %
    robot.inertia: {uniform: {low: 0.42588, high: 0.52052}}                   # kg m^2, +-10 %
  store: [e, e_c, tau, H_hat]     # 1 MB a case; metrics are computed from every signal
