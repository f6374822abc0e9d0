# @package _global_
# The paper's dataset sizes (Jaheen et al. 2026, Table 3): collision-free samples per DoF.
profile:
  name: paper
dofs: [5, 6, 7, 8, 9]
generate:
  n_free: {dof5: 7209, dof6: 20000, dof7: 41173, dof8: 96257, dof9: 131229}
