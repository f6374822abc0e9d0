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

  train:
    foreach: ${dofs}
    do:
      cmd: python pipelines/train.py --dof ${item}
      deps:
        - pipelines/train.py
        - src/carmkin/stages.py
        - src/carmkin/encoding.py
        - src/carmkin/models.py
        - src/carmkin/tuning.py
        - data/raw/dof${item}
        - data/splits/dof${item}
      params:
        - model
        - train
        - tuning.n_trials
        - tuning.mlp_max_epochs
        - tuning.timeout_s
      outs:
        - models/dof${item}

  evaluate:
    foreach: ${dofs}
    do:
      cmd: python pipelines/evaluate.py --dof ${item}
      deps:
        - pipelines/evaluate.py
        - src/carmkin/stages.py
        - src/carmkin/evaluation.py
        - src/carmkin/encoding.py
        - data/raw/dof${item}
        - data/splits/dof${item}
        - models/dof${item}
      params:
        - evaluate
      outs:
        - reports/results/dof${item}.csv:
            cache: false
        - reports/metrics/evaluate/dof${item}.json:
            cache: false

  results:
    cmd: python pipelines/results.py
    deps:
      - pipelines/results.py
      - src/carmkin/stages.py
      - reports/results
    params:
      - dofs
    outs:
      - reports/results.csv:
          cache: false
      - reports/metrics/results.json:
          cache: false

  compare:
    cmd: python pipelines/compare.py
    deps:
      - pipelines/compare.py
      - src/carmkin/report.py
      - src/carmkin/paper.py
      - reports/results.csv
      - reports/metrics/results.json
    outs:
      - reports/results.md:
          cache: false

metrics:
  - reports/metrics/generate
  - reports/metrics/split
  - reports/metrics/evaluate
  - reports/metrics/results.json

plots:
  - reports/figures
