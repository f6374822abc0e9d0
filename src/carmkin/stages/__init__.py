"""The DVC stages, one module each (``configure`` reads the settings, ``run`` does the work), and their
runner.

Importing this package makes OpenMP threads wait passively (``OMP_WAIT_POLICY=PASSIVE`` unless set), before
any OpenMP library loads: the train and headline stages run network worker processes beside LightGBM's
threads, and after a random forest's threaded fit a spinning LightGBM cross-validation ran 1.6 s -> 279 s
beside two torch trainers (0.8 s passive). Scheduling only, never a result."""

import os

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
