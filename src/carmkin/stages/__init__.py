"""The DVC stages, one module each (``configure`` reads the settings, ``run`` does the work), and their
runner."""
