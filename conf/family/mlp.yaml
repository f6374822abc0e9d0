# carmkin's MLP recipe (the paper's architecture family, tuned): ReLU, Adam, MSE, early stopping on the
# validation subset (patience 30), learning rate x0.9 after 20 stagnant epochs. The epoch caps are the
# profile's (tuning.mlp_max_epochs). Extended by model/mlp, mlp_small and mlp_pca.
estimator: {_target_: carmkin.learning.families.mlp}
network: true
n_trials: 2
fixed: {patience: 30, lr_patience: 20, lr_factor: 0.9}
sources:
  patience: "paper: sections 3.5.5 and 3.6 (Adam, MSE, <= 300 epochs, patience 30, lr x0.9 after 20)"
  lr_patience: "paper: sections 3.5.5 and 3.6 (Adam, MSE, <= 300 epochs, patience 30, lr x0.9 after 20)"
  lr_factor: "paper: sections 3.5.5 and 3.6 (Adam, MSE, <= 300 epochs, patience 30, lr x0.9 after 20)"
search:
  lr: {type: float, low: 3.0e-4, high: 3.0e-3, log: true}
  batch_size: {type: categorical, choices: [128, 256]}  # the paper used 32; CPU budget
