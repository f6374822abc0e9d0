# @package model.mlp_pca
# The paper's protocol (conf/protocol/paper.yaml): the paper's MLP recipe (conf/family/paper_mlp.yaml) with
# its 256/128/64 architecture and PCA on the inputs. The paper names no PCA variance share and no range for
# it: fixed at 0.99, not tuned (at FK every standardized joint has the same variance, so any share above
# (n-1)/n keeps them all).
defaults: [/family/base@_here_, /family/paper_mlp@_here_, _self_]
label: MLP with PCA on the inputs (torch)
fixed: {pca_variance: 0.99}
sources: {pca_variance: "carmkin: the paper names no variance share; 0.99"}
paper:
  architecture: {values: {hidden: [256, 128, 64], dropout: [0.3, 0.2]}, source: "section 3.6: 256/128/64, dropout 0.3/0.2, with PCA"}
