# @package model.mlp_small
# The paper's protocol (conf/protocol/paper.yaml): the paper's MLP recipe (conf/family/paper_mlp.yaml) with
# its first variant, 128/64/32 without dropout.
defaults: [/family/base@_here_, /family/paper_mlp@_here_, _self_]
label: MLP 128/64/32 (torch)
paper:
  architecture: {values: {hidden: [128, 64, 32], dropout: []}, source: "section 3.5.5: the 128/64/32 variant"}
