# @package model.mlp_pca
# The same MLP with PCA on the standardized inputs (components kept for a variance share).
defaults: [/family/base@_here_, /family/mlp@_here_, _self_]
label: MLP with PCA on the inputs (torch)
fixed: {hidden: [256, 128, 64], dropout: [0.3, 0.2]}
sources: {hidden: "paper: section 3.6: 256/128/64, dropout 0.3/0.2, with PCA", dropout: "paper: section 3.6: 256/128/64, dropout 0.3/0.2, with PCA"}
search:
  pca_variance: {type: float, low: 0.95, high: 0.9999}
