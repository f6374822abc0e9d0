# The paper's MLP recipe (sections 3.5.5 and 3.6), every value its own: nothing to tune, no study
# (optima.csv: source paper). Extended by model/paper_mlp, paper_mlp_small and paper_mlp_pca.
estimator: {_target_: carmkin.learning.families.mlp}
network: true
paper:
  recipe: {values: {patience: 30, lr_patience: 20, lr_factor: 0.9, lr: 0.001, batch_size: 32, max_epochs: 300}, source: "sections 3.5.5 and 3.6: Adam lr 1e-3, MSE, batch 32, <= 300 epochs, patience 30, lr x0.9 after 20"}
