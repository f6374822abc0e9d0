# carmkin pipeline. Every stage reads the composed params.yaml (see conf/ and README).
# Run with the project's virtual environment first on PATH (make repro does this).
stages:
  generate:
    foreach: ${dofs}
    do:
      cmd: python pipelines/generate.py --dof ${item}
      deps:
        - pipelines/generate.py
        - src/carmkin/stages.py
        - src/carmkin/dataset.py
        - src/carmkin/robot.py
        - src/carmkin/collision.py
        - src/carmkin/redundancy.py
        - src/carmkin/files.py
        - src/carmkin/plots.py
        - src/carmkin/data/carm_table.urdf
      params:
        - generate.seed
        - generate.batch_size
        - generate.n_free.dof${item}
        - robot.near_margin_mm
        - robot.ik
      outs:
        - data/raw/dof${item}
        - reports/metrics/generate/dof${item}.json:
            cache: false
        - reports/figures/workspace_dof${item}.png:
            cache: false

  split:
    foreach: ${dofs}
    do:
      cmd: python pipelines/split.py --dof ${item}
      deps:
        - pipelines/split.py
        - src/carmkin/stages.py
        - src/carmkin/splits.py
        - src/carmkin/dataset.py
        - src/carmkin/files.py
        - src/carmkin/plots.py
        - data/raw/dof${item}
      params:
        - split
      outs:
        - data/splits/dof${item}
        - reports/metrics/split/dof${item}.json:
            cache: false
        - reports/figures/split_dof${item}.png:
            cache: false

metrics:
  - reports/metrics/generate
  - reports/metrics/split

plots:
  - reports/figures
