# @package model.mlp_pca
# The same MLP with PCA on the standardized inputs (components kept for a variance share).
fixed: {hidden: [256, 128, 64], dropout: [0.3, 0.2], patience: 30, lr_patience: 20, lr_factor: 0.9}
search:
  lr: {type: float, low: 3.0e-4, high: 3.0e-3, log: true}
  batch_size: {type: categorical, choices: [128, 256]}  # the paper used 32; CPU budget
  pca_variance: {type: float, low: 0.95, high: 0.9999}
