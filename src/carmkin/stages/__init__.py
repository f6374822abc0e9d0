"""The DVC stages, one module each (``configure`` reads the settings, ``run`` does the work), and their
runner.

Importing this package makes OpenMP threads wait passively (``OMP_WAIT_POLICY=PASSIVE`` unless set), before
any OpenMP library loads: the train and headline stages run network worker processes beside LightGBM's
threads; a boosting study beside two torch trainers took 43.7 s spinning, 29.4 s passive
(``carmkin tune``, docs/pipeline.md). Scheduling only, never a result."""

import os

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
