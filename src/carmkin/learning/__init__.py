"""Learning: encodings, the model families, Optuna tuning, metrics in physical units, importances."""
