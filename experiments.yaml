# The paper's section 4: a wheeled mobile robot tracks a figure eight, nominal and
# disturbed, under KNC (52) with or without its neural term and one of three torque
# controllers: Control 1 = CTC (85), Control 2 = NNC (88), Control 3 = TNC (62).
# Every parameter is written out at its paper value; units are in the comments.
name: paper
description: PANC section 4, the twelve cases (nominal|disturbed x KNC plain|neural x CTC|NNC|TNC)

simulation:
  dt: 0.001                  # s, explicit Euler step (section 4)
  duration: 125.66370614359172  # s, T = 40 pi, one full figure-eight cycle
  record_every: 10           # store the signals every 10 steps (and the last step)
  integrator: euler          # the paper's method
  divergence_bound: 1000.0   # a case diverges when |v_l| or |omega_a| exceeds this

trajectory:                  # (21): x_r = a_x sin(w_x t), y_r = a_y sin(w_y t)
  kind: figure_eight
  amplitude: [1.0, 1.0]      # m
  frequency: [0.1, 0.05]     # rad/s

robot:                       # Magellan PRO, (82)-(83)
  mass: 22.9644              # kg, m
  inertia: 0.4732            # kg m^2, I
  q0: [0.2, -0.3, 1.0471975511965976]  # m, m, rad: x, y, theta = pi/3, absolute; or
                             # {relative: [dx, dy, dtheta]} from the reference at t = 0
  v0: [0.0, 0.0]             # m/s, rad/s: not given by the paper

disturbance:                 # the `disturbed` scenario only
  d_v:                       # (80): offset + amplitude * [sin(w_1 t), cos(w_2 t)]
    offset: [0.5, 0.8]       # m/s, rad/s
    amplitude: [0.1, 0.1]    # m/s, rad/s
    frequency: [0.01, 0.01]  # rad/s
  f_s: [1.5, 1.5]            # N, Coulomb friction (81)
  sensors_see_disturbance: true  # the sensors measure v + d_v (docs/model.md)

controllers:
  knc:                       # (52), (56)
    k1: 1.0
    k2: 1.0
    k3: 0.25
    Kp: [7.5, 15.0]          # diagonal of K_p
    Gamma: 0.37              # learning rate Gamma_sigma*
    network:                 # on sigma* (2 inputs)
      neurons: 25
      width: 1.224744871391589  # sqrt(1.5), the Gaussian's standard deviation
      range: [-1.0, 1.0]
      layout: diagonal
    on_singular: stop        # or floor (docs/model.md)
  ctc:                       # (85), (86)
    Kr: [5.0, 5.0]           # 1/s
    H_bar: [22.9644, 0.4732]  # kg, kg m^2: CTC's own model of diag(m, I), kept when robot changes
  nnc:                       # (88)-(90)
    Gamma: [120.0, 25.0]
    Kv: [45.0, 25.0]
  tnc:                       # (61), (62), (65), (70)
    Lambda: [0.5, 0.5]
    Ks: [20.0, 12.0]
    inertia_network:         # on q = [x, y, theta] (3 inputs)
      neurons: 25
      width: 4.0
      range: [-1.0, 1.0]
      layout: diagonal
    Gamma_H: [3.75, 10.0]
    k_H: 0.01
    robust_network:          # on s (2 inputs)
      neurons: 25
      width: 1.224744871391589  # sqrt(1.5)
      range: [-1.0, 1.0]
      layout: diagonal
    Gamma_P: [0.5, 0.5]
    k_P: 0.01

metrics:
  tail_window: 25.0          # s: the metrics' `tail` is the last 25 s of a run

grid:                        # 2 x 2 x 3 = the paper's twelve cases
  scenario: [nominal, disturbed]
  knc: [plain, neural]
  torque: [ctc, nnc, tnc]

# Per-case changes go here, by case id, e.g.
#   disturbed-neural-tnc: {controllers: {tnc: {Ks: [25.0, 12.0]}}}
overrides: {}

# Extra named cases beside the grid, e.g. a circle, started as the paper starts the
# figure eight: q(0) = q_r(0) + (0.2, -0.3, pi/3 - atan2(0.05, 0.1)) (docs/model.md)
#   circle-tnc: {scenario: disturbed, knc: neural, torque: tnc,
#                trajectory: {kind: circle, radius: 1.0, angular_rate: 0.1},
#                robot: {q0: {relative: [0.2, -0.3, 0.5836]}}}
cases: {}
