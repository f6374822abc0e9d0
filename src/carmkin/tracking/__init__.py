"""MLflow: one run per stage, the pyfunc wrapper of a fitted model."""
