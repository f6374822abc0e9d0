# @package model.mlp_pca_multi
# The paper's protocol, its method section's reading (section 3: "All models are configured for multi-output
# regression", MIMO): one network for every component of a direction, trained with the paper's MLP recipe
# uncapped (conf/family/paper_mlp.yaml: up to 300 epochs, early stopping), beside the per-component mlp_pca.
defaults: [/family/base@_here_, /family/paper_mlp@_here_, _self_]
label: MLP 256/128/64 with dropout and PCA on the inputs, one network for every component (torch)
outputs: multi
epoch_cap: false
fixed: {pca_variance: 0.99}
sources: {pca_variance: "carmkin: the paper names no variance share; 0.99"}
paper:
  architecture: {values: {hidden: [256, 128, 64], dropout: [0.3, 0.2]}, source: "section 3.6: 256/128/64, dropout 0.3/0.2, with PCA"}
