# What would it take for the inertia estimates to come out as the paper shows them
# (claims R1-R4 of docs/claims.md)? Under the defaults they do not. This study sweeps
# what acts on them:
#   - NNC (90): the adaptation gain Gamma-bar, x1 or x10, and the initial estimates
#     W(0) = [m_hat, I_hat], zero or the true (22.9644, 0.4732);
#   - TNC (70): the gain Gamma_H, x1 or x10, the e-modification k_H, 0.01 or none, and
#     the initial H_hat(0), zero or the true inertia;
#   - v(0) = 0, or the reference's velocity at t = 0 (a smaller first transient);
#   - one figure-eight cycle (T = 40 pi s), or four (T = 160 pi s).
# The five cases that claims R1-R4 read. 2^7 = 128 points x 5 cases = 640 runs.
name: inertia-study
description: what the NNC and TNC inertia estimates need to reach the true inertia

grid:
  scenario: [nominal, disturbed]
  knc: [plain]
  torque: [nnc, tnc]

cases:
  nominal-neural-tnc: {scenario: nominal, knc: neural, torque: tnc}

study:
  sweep:
    controllers.nnc.Gamma: [[120.0, 25.0], [1200.0, 250.0]]
    controllers.nnc.H_hat0: [[0.0, 0.0], [22.9644, 0.4732]]   # kg, kg m^2
    controllers.tnc.Gamma_H: [[3.75, 10.0], [37.5, 100.0]]
    controllers.tnc.k_H: [0.01, 0.0]
    controllers.tnc.H_hat0: [[0.0, 0.0], [22.9644, 0.4732]]   # kg, kg m^2
    robot.v0: [[0.0, 0.0], reference]
    simulation.duration: [125.66370614359172, 502.6548245743669]  # s: 1 and 4 cycles
  store: [e, H_hat]
