"""The ``carmkin`` command line (:mod:`carmkin.cli.main`), one module per verb."""
