# How do the paper's results hold on a less ideal robot? The paper's loop is ideal:
# unlimited torque, exact sensors, a controller at the plant's 1 ms step, explicit Euler.
# This study runs its twelve cases (section 4) under every combination of:
#   - the integrator of the plant: explicit Euler (the paper's) or RK4;
#   - the controller's sample time: 1 ms (every step, the paper's), 10 ms (100 Hz) or
#     50 ms (20 Hz), the torque held between samples;
#   - a torque limit [tau_1max, tau_2max]: none, [50, 5] or [30, 3] (N, N m); the paper
#     run's peak torques are 85-197 N and 0.39-18.4 N m, all in the first second;
#   - white noise on the measured velocity, standard deviations [sigma_v, sigma_omega]:
#     none, [0.005, 0.01] or [0.05, 0.1] (m/s, rad/s), drawn at each control sample.
# 2 x 3 x 3 x 3 = 54 sweep points; point 0 (every first value) is the paper's loop. Each
# point has 20 worlds that draw the start pose, the disturbance, the friction and the
# plant as examples/robustness.yaml does, and each world its own noise seed (from
# study.seed, docs/studies.md). 54 x 20 x 12 = 12,960 runs of T = 40 pi s; only the
# metrics and the claims are kept (store: []). `panc claims RESULTS` gives each claim
# per point as k / 20 worlds with its Wilson interval.
name: realism
description: the paper's twelve cases under torque limits, velocity noise, sampled control and RK4

grid:
  scenario: [nominal, disturbed]
  knc: [plain, neural]
  torque: [ctc, nnc, tnc]

study:
  sweep:
    simulation.integrator: [euler, rk4]
    controllers.sample_time: [null, 0.01, 0.05]                     # s
    robot.torque_limit: [null, [50.0, 5.0], [30.0, 3.0]]           # N, N m
    sensors.noise.velocity: [[0.0, 0.0], [0.005, 0.01], [0.05, 0.1]]  # m/s, rad/s
  samples: 20
  seed: 2027
  vary:
    robot.q0: {uniform: {low: [0.0, -0.5, 0.747], high: [0.4, -0.1, 1.347]}}  # m, m, rad
    disturbance.d_v.offset: {uniform: {low: [0.4, 0.64], high: [0.6, 0.96]}}   # m/s, rad/s
    disturbance.d_v.amplitude: {uniform: {low: 0.05, high: 0.15}}             # m/s, rad/s
    disturbance.f_s: {uniform: {low: 1.0, high: 2.0}}                         # N, N m
    robot.mass: {uniform: {low: 20.668, high: 25.261}}                        # kg, +-10 %
    robot.inertia: {uniform: {low: 0.42588, high: 0.52052}}                   # kg m^2, +-10 %
  store: []
