"""One source of truth: conf/ composed by Hydra is params.yaml, and bad values are refused by key."""

from __future__ import annotations

import copy

import pytest
import yaml
from pipelines.dvc_yaml import interpolated

from carmkin.cli.params import check_params
from carmkin.config import check_sections, compose, load_params, validate
from carmkin.errors import ConfigError, UnknownChoiceError
from carmkin.settings import Params
from tests.conftest import ROOT


@pytest.fixture(scope="module")
def composed() -> dict:
    return compose(conf_dir=ROOT / "conf")


def test_params_yaml_is_the_composition_of_conf(composed):
    assert yaml.safe_load((ROOT / "params.yaml").read_text()) == composed
    assert composed["profile"]["name"] == "paper"
    assert composed["generate"]["n_free"] == {
        "dof5": 7209,
        "dof6": 20000,
        "dof7": 41173,
        "dof8": 96257,
        "dof9": 131229,
    }


def test_smoke_profile_overrides_a_few_keys(composed):
    smoke = compose(["profile=smoke"], conf_dir=ROOT / "conf")
    validate(smoke)
    assert smoke["profile"]["name"] == "smoke"
    assert all(n <= 500 for n in smoke["generate"]["n_free"].values())
    assert smoke["robot"] == composed["robot"] and smoke["tracking"] == composed["tracking"]


def test_every_param_key_in_dvc_yaml_exists(composed):
    stages = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]
    for name, stage in stages.items():
        for dof in composed["dofs"]:
            for key in stage.get("do", stage).get("params", []):
                Params(composed).get(interpolated(key, composed, dof))  # raises ConfigError if absent


def _broken(composed, key, value):
    params = copy.deepcopy(composed)
    node = params
    *parents, last = key.split(".")
    for part in parents:
        node = node[part]
    node[last] = value
    return params


@pytest.mark.parametrize(
    "key, value, message",
    [
        ("dofs", [5, 10], "each DoF one of"),
        ("dofs", [], "non-empty list"),
        ("generate.n_free.dof5", 0, "integer >= 1"),
        ("generate.n_free.dof9", -5, "integer >= 1"),
        ("generate.batch_size", 2.5, "integer >= 1"),
        ("split.fractions", {"train": 0.7, "val": 0.2, "test": 0.2}, "sum to 1"),
        ("split.fractions", {"train": 0.7, "test": 0.3}, "exactly the keys"),
        ("split.domain.test_fraction", 1.5, "strictly between 0 and 1"),
        ("robot.near_margin_mm", -1, ">= 0"),
        ("robot.ik.weights.TV", 0, "> 0"),
        ("robot.ik.preferred.TL", 2.0, r"within \[0, 0.7\] m"),
        ("tracking.uri", "", "non-empty string"),
        ("model.gbm.search.max_iter", {"type": "int", "low": 500, "high": 100}, "low <= high"),
        ("model.rf.n_trials", 0, "integer >= 1"),
        ("tuning.max_trials", 0, "integer >= 1"),
        (
            "model.knn.search.colour",
            {"type": "int", "low": 1, "high": 2},
            "hyperparameters that carmkin.learning.families.knn takes",
        ),
        ("model.rf.sources", {}, "a source for exactly the fixed values"),
        ("model.rf.sources.n_jobs", "because", "a text starting with 'paper: ' or 'carmkin: '"),
        ("model.rf.fixed.n_jobs", "two", "values that carmkin.learning.families.rf accepts"),
        ("model.ridge.estimator._target_", "carmkin.learning.nowhere.ridge", "an importable callable"),
        ("model.ridge.network", "no", "true or false"),
        ("tuning.heartbeat.interval_s", 0, "integer >= 1"),
        ("tuning.heartbeat.grace_period_s", 30, r"integer > tuning.heartbeat.interval_s \(30\)"),
        ("tuning.heartbeat.retries", -1, "integer >= 0"),
        ("train.directions", ["fk", "sideways"], "drawn from"),
        ("train.cv_folds", 1, "integer >= 2"),
        ("robustness.sigmas", [0.01, -0.1], "numbers > 0"),
        ("robustness.repeats", 0, "integer >= 1"),
        ("interpret.dofs", [4], "drawn from dofs"),
        ("interpret.tree_component", "tw", "one of tx, ty, tz, rx, ry, rz"),
        ("revalidate.crosscheck_samples", 0, "integer >= 1"),
        ("ik_solver.tolerance_mm", 0, "> 0"),
        ("ik_solver", {"max_iterations": 40}, "exactly the keys"),
        ("model.gbm.fixed.booster", "xgb", "valid choices: hist, exact, lightgbm"),
        ("model.knn.sampler", "random", r"one of \['tpe', 'grid'\]"),
        (
            "model.ridge.search.alpha",
            {"type": "float", "low": 1e-3, "high": 1.0},
            "a grid needs discrete values",
        ),
        ("baseline.max_poses", -1, "integer >= 1"),
    ],
)
def test_bad_values_are_refused_naming_the_key(composed, key, value, message):
    with pytest.raises(ConfigError, match=message) as info:
        check_params(_broken(composed, key, value))
    assert key.split(".")[0] in str(info.value)


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("explain.tree_components", ["CL"], r"a non-empty list drawn from \['tx', 'ty', 'tz', 'rx'"),
        ("explain.tree_components", [], "a non-empty list"),
        ("explain.trees", [300, 100], "an increasing list"),
    ],
)
def test_bad_explain_values_are_refused_by_its_stage(composed, key, value, message):
    from carmkin.stages.explain import configure

    with pytest.raises(ConfigError, match=message) as info:
        configure(Params(_broken(composed, key, value)))
    assert key in str(info.value)


def test_a_family_without_its_declaration_names_what_is_missing(composed):
    with pytest.raises(ConfigError, match=r"missing \['epoch_cap', 'estimator', 'label', 'n_trials'") as info:
        check_params(_broken(composed, "model.svm", {"fixed": {}, "search": {}}))
    assert "model.svm" in str(info.value) and "/family/base@_here_" in str(info.value)


def test_unknown_joint_in_ik_settings_lists_the_choices(composed):
    with pytest.raises(UnknownChoiceError, match="valid choices: CL, CV, CH, TV, TL, TT"):
        check_params(_broken(composed, "robot.ik.weights.CW", 1.0))


def test_load_params_reports_a_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="carmkin params"):
        load_params(tmp_path / "params.yaml")


SETTINGS_MODULES = ("carmkin.settings", "carmkin.learning.settings", "carmkin.planning.settings")


@pytest.mark.parametrize("module", SETTINGS_MODULES)
def test_no_setting_has_a_default_that_conf_does_not_own(module):
    """Every settings dataclass takes each value from conf/: a field with a default would be a second source
    of truth beside conf/config.yaml (where the two could differ), so none has one."""
    import dataclasses
    import importlib
    import inspect

    classes = [c for _, c in inspect.getmembers(importlib.import_module(module), dataclasses.is_dataclass)]
    assert classes
    with_defaults = [
        f"{c.__name__}.{f.name}"
        for c in classes
        for f in dataclasses.fields(c)
        if f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
    ]
    assert with_defaults == []


@pytest.mark.parametrize("profile", ["paper", "smoke"])
@pytest.mark.parametrize("protocol", ["paper", "carmkin"])
def test_every_settings_section_reads_every_key_conf_gives_it(profile, protocol):
    """What conf/ composes is what the settings read: no key of params.yaml is left unread by
    :func:`carmkin.config.validate` and the sections only their stages check (headline, explain): a key
    nobody reads is a default nobody owns."""
    from carmkin.imaging.settings import imaging, patient_source
    from carmkin.stages.explain import configure as explain
    from carmkin.stages.headline import configure as headline
    from carmkin.stages.report import configure as report

    raw = compose([f"profile={profile}", f"protocol={protocol}"], conf_dir=ROOT / "conf")
    params = Params(raw)
    check_sections(params)
    headline(params)
    explain(params)
    report(params)
    imaging(params)  # the clinical verbs' sections (carmkin xray, ik, plan, show)
    patient_source(params)
    unread = sorted(k for k in leaves(raw) if not any(k == r or k.startswith(r + ".") for r in params.read))
    assert unread == []


def leaves(node: object, prefix: str = "") -> list[str]:
    """The dotted keys of every leaf of a nested mapping (a list is a leaf)."""
    if not isinstance(node, dict) or not node:
        return [prefix]
    return [leaf for k, v in node.items() for leaf in leaves(v, f"{prefix}.{k}" if prefix else str(k))]


def test_train_stage_and_workers_share_one_study_definition(composed):
    from carmkin.learning.tuning import study_spec
    from carmkin.stages.train import configure

    stage = configure(Params(composed), 9)
    spec = study_spec("paper", 9, "ik", "mlp", "TL", stage.families, stage.tuning, stage.train)
    assert spec.name_prefix == "paper-dof9-ik-mlp-TL" and spec.n_trials == 0 and not spec.tunes
    assert spec.source == "paper" and spec.model_config["fixed"]["batch_size"] == 32
    assert spec.model_config["fixed"]["max_epochs"] == 300  # the paper's budget: no CV folds to cap
    assert spec.sources["max_epochs"]["source"].startswith("paper: ")
    own = configure(Params(compose(["protocol=carmkin"], conf_dir=ROOT / "conf")), 9)
    tuned = study_spec("paper", 9, "fk", "mlp", "tx", own.families, own.tuning, own.train)
    assert tuned.tunes and tuned.model_config["fixed"]["max_epochs"] == own.tuning.cv_epochs  # CV capped
    gbm = study_spec("paper", 9, "ik", "gbm", "TL", stage.families, stage.tuning, stage.train)
    assert (
        gbm.source == "tuned" and gbm.n_trials == 12
    )  # the grid: 2 learning rates x 3 tree counts x 2 depths
    assert spec.folds == composed["train"]["cv_folds"] and spec.seed == composed["train"]["seed"]


def test_a_sweep_job_is_one_dof_one_direction_and_generates_in_process(tmp_path):
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    from carmkin.cli.sweep import job_params

    with initialize_config_dir(version_base="1.3", config_dir=str(ROOT / "conf")):
        cfg = hydra_compose("sweep", overrides=["dof=9", "direction=ik", "model=knn", "profile=smoke"])
    params, dof, direction = job_params(cfg, tmp_path)
    assert (dof, direction, params["dofs"], params["train"]["directions"]) == (9, "ik", [9], ["ik"])
    assert list(params["model"]) == ["knn"]
    assert params["generate"]["workers"] == 1  # no fork of a process that already runs threads
    assert params["tracking"]["uri"] == f"sqlite:///{(tmp_path / 'mlflow.db').resolve()}"


def test_paper_entries_fix_their_values_and_narrow_the_search_in_order(composed):
    from carmkin.learning.settings import families
    from carmkin.learning.tuning import study_space

    chosen = families(Params(composed))
    fixed, search, given = study_space(chosen["rf"], 9, "fk", "tx")
    assert fixed["n_estimators"] == 300 and "n_estimators" not in search  # the later entry wins
    assert given["n_estimators"]["source"].startswith("paper: section 3.6")
    assert given["max_leaf_nodes"]["source"].startswith("carmkin: ")  # a fixed value, with carmkin's reason
    fixed, search, given = study_space(chosen["rf"], 9, "ik", "TL")
    assert "n_estimators" not in fixed and search["n_estimators"]["choices"] == [100, 150, 200]
    fixed, search, _ = study_space(chosen["gbm"], 9, "fk", "rx")
    assert fixed["learning_rate"] == 0.1 and set(search) == {"n_estimators", "max_depth"}
    _, search, given = study_space(chosen["gbm"], 9, "ik", "TL")
    assert set(search) == {"learning_rate", "n_estimators", "max_depth"}
    assert {n: s["source"] for n, s in given.items() if n in search} == dict.fromkeys(search, "tuned")


@pytest.mark.parametrize(
    "entry, message",
    [
        ({"values": {"alpha": 1.0}}, "where the paper reports it"),
        ({"values": {"alpha": 1.0}, "source": "x", "components": ["tw"]}, "a non-empty list drawn from"),
        ({"source": "x"}, "values or search"),
        ({"values": {"alpha": 1.0}, "source": "x", "units": "mm"}, "keys drawn from"),
    ],
)
def test_a_bad_paper_entry_is_refused_naming_it(composed, entry, message):
    with pytest.raises(ConfigError, match=message) as info:
        check_params(_broken(composed, "model.ridge.paper", {"bad": entry}))
    assert "model.ridge.paper.bad" in str(info.value)


def test_an_epoch_cap_missing_for_a_trained_dof_is_refused_before_training(composed):
    from carmkin.stages.train import configure

    broken = _broken(composed, "tuning.mlp_max_epochs.refit", {"dof5": 300})
    with pytest.raises(ConfigError, match="tuning.mlp_max_epochs.refit.dof9"):
        configure(Params(broken), 9)


def test_the_slurm_launcher_composes_into_a_submitit_slurm_launcher():
    """conf/hydra/launcher/carmkin_slurm.yaml composed with the sweep app and built (nothing submitted)."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    overrides = ["hydra/launcher=carmkin_slurm", "hydra.launcher.partition=cpu", "dof=5"]
    with initialize_config_dir(version_base="1.3", config_dir=str(ROOT / "conf")):
        cfg = hydra_compose("sweep", overrides=overrides, return_hydra_config=True)
    launcher = cfg.hydra.launcher
    assert launcher._target_ == "hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher"
    assert (launcher.partition, launcher.cpus_per_task, launcher.mem_gb) == ("cpu", 2, 8)
    assert (launcher.timeout_min, launcher.array_parallelism) == (240, 16)
    folder = OmegaConf.select(cfg, "hydra.launcher.submitit_folder", throw_on_missing=True)
    assert folder.startswith("build/sweeps/") and folder.endswith("/.submitit/%j")
    built = instantiate(launcher)
    assert type(built).__name__ == "SlurmLauncher" and built.params["partition"] == "cpu"


def test_the_paper_rmse_and_r2_of_a_cell_imply_its_target_sd():
    """R2 = 1 - MSE / Var: RMSE 0.23-0.64 mm with R2 0.92-0.99 bound the SD by 0.23 / sqrt(0.08) and
    0.64 / sqrt(0.01)."""
    from carmkin.reporting.paper import PAPER_SPREADS

    low, high = PAPER_SPREADS[0].implied_sd()
    assert low == pytest.approx(0.23 / 0.08**0.5) and high == pytest.approx(6.4)
