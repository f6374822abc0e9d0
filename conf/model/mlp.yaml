# @package model.mlp
# The paper's MLP preset, tuned: 256/128/64 ReLU, dropout 0.3/0.2 (carmkin's recipe: conf/family/mlp.yaml).
defaults: [/family/base@_here_, /family/mlp@_here_, _self_]
label: MLP 256/128/64 with dropout (torch)
fixed: {hidden: [256, 128, 64], dropout: [0.3, 0.2]}
sources: {hidden: "paper: section 3.6: 256/128/64, dropout 0.3/0.2", dropout: "paper: section 3.6: 256/128/64, dropout 0.3/0.2"}
