# A batch of closed-loop runs (the `batch` command, docs/sweeps.md): the shear-feedback
# scenario over shear gains and beam inertia ratios, 4 s each, offline by default.
#   batch batches/shear_gains.yaml --out results/gains                     # offline, 2 workers
#   batch batches/shear_gains.yaml --out results/gains_sim --controller-in sim
scenario: shear_feedback_on
grid:
  controller.parameters.k_f: [0.0, -0.02, -0.04, -0.0576, -0.08]
  model.mu_b: [0.05, 0.1, 0.2]
window: [3.5, 4.0]
