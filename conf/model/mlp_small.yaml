# @package model.mlp_small
# The paper's first MLP variant: 128/64/32 ReLU without dropout; otherwise the mlp recipe.
defaults: [/family/base@_here_, /family/mlp@_here_, _self_]
label: MLP 128/64/32 (torch)
fixed: {hidden: [128, 64, 32], dropout: []}
sources: {hidden: "paper: section 3.5.5: the 128/64/32 variant", dropout: "paper: section 3.5.5: the 128/64/32 variant, no dropout"}
