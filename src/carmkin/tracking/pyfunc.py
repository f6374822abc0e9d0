"""The MLflow pyfunc wrapper of a fitted :class:`carmkin.learning.models.KinematicsModel`, and logging it."""

from __future__ import annotations

from pathlib import Path

import mlflow
import mlflow.pyfunc


class CarmkinPyfunc(mlflow.pyfunc.PythonModel):
    """MLflow wrapper of a :class:`carmkin.learning.models.KinematicsModel` (input and output columns in
    m/deg).

    MLflow warns once at import that ``predict`` has no type hints: the signature is given
    explicitly when logging instead.
    """

    def load_context(self, context):
        import joblib

        self.model = joblib.load(context.artifacts["bundle"]).single_threaded()

    def predict(self, context, model_input, params=None):
        return self.model.predict(model_input)


def log_kinematics_model(bundle_path: Path, example_inputs, example_outputs, name: str = "model") -> str:
    """Log a fitted model bundle as an MLflow pyfunc model with signature and input example; return its
    URI."""
    from mlflow.models import infer_signature

    info = mlflow.pyfunc.log_model(
        name=name,
        python_model=CarmkinPyfunc(),
        artifacts={"bundle": str(bundle_path)},
        signature=infer_signature(example_inputs, example_outputs),
        input_example=example_inputs,
        pip_requirements=["carmkin", "mlflow", "scikit-learn", "torch", "pin"],
    )
    return info.model_uri
