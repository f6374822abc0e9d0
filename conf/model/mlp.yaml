# @package model.mlp
# The paper's MLP preset: 256/128/64 ReLU, dropout 0.3/0.2, Adam, MSE, early stopping on the
# validation subset (patience 30), learning rate x0.9 after 20 stagnant epochs.
# max_epochs is set by the profile (tuning.mlp_max_epochs).
fixed: {hidden: [256, 128, 64], dropout: [0.3, 0.2], patience: 30, lr_patience: 20, lr_factor: 0.9}
search:
  lr: {type: float, low: 3.0e-4, high: 3.0e-3, log: true}
  batch_size: {type: categorical, choices: [128, 256]}  # the paper used 32; CPU budget
