"""DVC stage `results`: reports/results.csv over all DoFs, and the best model per DoF and direction registered."""

import argparse

from carmkin.cli import run_guarded
from carmkin.config import load_params
from carmkin.stages import run_results

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--params", default="params.yaml", help="composed params file (default: params.yaml)")
    args = parser.parse_args()
    run_guarded(lambda: run_results(load_params(args.params)))
