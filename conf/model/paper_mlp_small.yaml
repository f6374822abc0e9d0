# @package model.mlp_small
# The paper's protocol (conf/protocol/paper.yaml) for this family: `paper` entries are the values and
# ranges the paper reports (with where), the search the grid over what it leaves open.
# Every value is the paper's: nothing to tune, no study (optima.csv: source paper).
fixed: {}
search: {}
paper:
  - {values: {hidden: [128, 64, 32], dropout: []}, source: "section 3.5.5: the 128/64/32 variant"}
  - {values: {patience: 30, lr_patience: 20, lr_factor: 0.9, lr: 0.001, batch_size: 32}, source: "sections 3.5.5 and 3.6: Adam lr 1e-3, MSE, batch 32, <= 300 epochs, patience 30, lr x0.9 after 20"}
