# @package model.mlp
# The paper's protocol (conf/protocol/paper.yaml): the paper's MLP recipe (conf/family/paper_mlp.yaml) with
# its 256/128/64 architecture.
defaults: [/family/base@_here_, /family/paper_mlp@_here_, _self_]
label: MLP 256/128/64 with dropout (torch)
paper:
  architecture: {values: {hidden: [256, 128, 64], dropout: [0.3, 0.2]}, source: "section 3.6: 256/128/64, dropout 0.3/0.2"}
