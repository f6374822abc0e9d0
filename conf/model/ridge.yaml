# @package model.ridge
# Ridge regression on standardized features (the paper's linear baseline).
fixed: {}
search:
  alpha: {type: float, low: 1.0e-6, high: 10.0, log: true}
