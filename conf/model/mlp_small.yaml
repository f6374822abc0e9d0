# @package model.mlp_small
# The paper's first MLP variant: 128/64/32 ReLU without dropout; otherwise the mlp recipe.
fixed: {hidden: [128, 64, 32], dropout: [], patience: 30, lr_patience: 20, lr_factor: 0.9}
search:
  lr: {type: float, low: 3.0e-4, high: 3.0e-3, log: true}
  batch_size: {type: categorical, choices: [128, 256]}
