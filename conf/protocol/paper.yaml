# @package _global_
# The paper's protocol (Jaheen et al. 2026, sections 3.3-3.6 and Table 5), literally where it says
# something, tuned by an exhaustive grid (Optuna's GridSampler, 5-fold CV on >= 10,000 training rows)
# where it leaves a value open. Each `paper:` entry names where the paper reports it; optima.csv
# records per model which values came from the paper (`from_paper`) and which were tuned.
defaults:
  - override /model: [paper_ridge, paper_knn, paper_rf, paper_gbm, paper_mlp_small, paper_mlp, paper_mlp_pca, paper_mlp_small_multi, paper_mlp_multi, paper_mlp_pca_multi]

robot:
  pose_convention: xyz     # MATLAB "XYZ" Euler angles, R = Rx(rx) Ry(ry) Rz(rz) (section 3.3)

train:
  encoding: {revolute: degrees, rotation: euler}   # raw joint angles and Euler angles, as the paper had them
  cv_rows: 10000

tuning:
  # The recipe's 300 epochs at 5 DoF (early stopping ends them); capped at the larger DoFs to fit the
  # 150-minute budget (docs/pipeline.md: measured 9-DoF training, and the `headline` stage's capped-against-uncapped
  # comparison at 5 DoF).
  mlp_max_epochs: {cv: 10, refit: {dof5: 300, dof6: 40, dof7: 20, dof8: 10, dof9: 8}}
