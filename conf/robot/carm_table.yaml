# The C-arm + table robot (URDF shipped in the package: carmkin/data/carm_table.urdf).
# rx ry rz (deg) of the data, the models and `carmkin fk` / `ik` files: zyx is R = Rz(rz) Ry(ry) Rx(rx),
# xyz is R = Rx(rx) Ry(ry) Rz(rz) (MATLAB's "XYZ", the paper's: there rx ry rz are CW CT CO).
pose_convention: zyx
# The CT on the table top of the clinical verbs (ik, plan, show, xray; --patient overrides): none | example
# (DiffDRR's chest CT, diffdrr/data/cxr.nii.gz, with its organ and vertebra labels) | a NIfTI file or a DICOM
# series folder. The datasets keep none: the paper's labels are C-arm against table only.
patient: example
# Active joints of each DoF configuration (Jaheen et al. 2026, section 3.1); the others are locked at 0.
# A new one is added here alone (with its generate.n_free and tuning.mlp_max_epochs.refit entries) where it
# keeps what carmkin.choices.configurations checks: codes in file column order, CW CT CO and a prismatic joint
# (the closed-form IK), and a largest configuration with every joint.
configurations:
  dof5: [CV, CW, CH, CT, CO]
  dof6: [CL, CV, CW, CH, CT, CO]
  dof7: [CL, CV, CW, CH, CT, CO, TT]
  dof8: [CL, CV, CW, CH, CT, CO, TV, TT]
  dof9: [CL, CV, CW, CH, CT, CO, TV, TL, TT]
near_margin_mm: 20.0     # a collision-free sample closer than this to the table is labelled `near`
ik:
  # Redundancy resolution (docs/pipeline.md, "IK labels"): q_ik minimises sum w_i (q_i - preferred_i)^2
  # over the prismatic joints, in metres, subject to reaching the pose within the limits.
  preferred: {CL: 0.0, CV: 0.23, CH: 0.075, TV: 0.18, TL: 0.35, TT: 0.0}
  weights: {CL: 1.0, CV: 1.0, CH: 1.0, TV: 10.0, TL: 10.0, TT: 10.0}
