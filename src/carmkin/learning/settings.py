"""The learning sections of the composed params, typed and checked once: ``train``, ``model`` (the families,
each declared by one ``conf/model/NAME.yaml``), ``tuning`` and ``headline``.

Every value comes from ``conf/`` (no field here has a default; ``conf/family/base.yaml`` holds what a family
file may leave out). Errors name the key, its value and what is allowed.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from carmkin.choices import (
    DIRECTIONS,
    DOF_CONFIGURATIONS,
    JOINT_CODES,
    POSE_COMPONENTS,
    POSE_CONVENTIONS,
    REVOLUTE_ENCODINGS,
    ROTATION_ENCODINGS,
)
from carmkin.errors import ConfigError, UnknownChoiceError
from carmkin.settings import Params, Sampling, dofs, sampling

PARAM_TYPES = ("float", "int", "categorical")
SAMPLERS = ("tpe", "grid")
#: The keys of ``model.<family>`` (``conf/family/base.yaml`` gives the optional ones).
FAMILY_KEYS = (
    "label",
    "estimator",
    "network",
    "epoch_cap",
    "outputs",
    "staged",
    "n_trials",
    "sampler",
    "fixed",
    "sources",
    "search",
    "paper",
)
#: ``model.<family>.outputs``: one estimator per component (the paper's results section) or one for every
#: component of a direction (its method section's multi-output reading, "MIMO").
OUTPUTS = ("per_component", "multi")
#: How a fixed value's source starts: the paper said so, or carmkin chose it (and says why).
SOURCE_KINDS = ("paper: ", "carmkin: ")
REPORTED_KEYS = ("values", "search", "source", "directions", "dofs", "components")


@dataclass(frozen=True)
class Encoding:
    """``train.encoding``: how revolute joints and rotations are fed to and learned by the models."""

    revolute: str
    rotation: str

    def __post_init__(self):
        if self.revolute not in REVOLUTE_ENCODINGS:
            raise UnknownChoiceError("train.encoding.revolute", self.revolute, REVOLUTE_ENCODINGS)
        if self.rotation not in ROTATION_ENCODINGS:
            raise UnknownChoiceError("train.encoding.rotation", self.rotation, ROTATION_ENCODINGS)


def encoding(params: Params, key: str) -> Encoding:
    """An :class:`Encoding` from the mapping at ``key`` (``train.encoding``, ``headline.own_encoding``)."""
    value = params.mapping(key, "a mapping with exactly the keys revolute and rotation")
    if sorted(value) != ["revolute", "rotation"]:
        raise ConfigError(key, value, "a mapping with exactly the keys revolute and rotation")
    return Encoding(str(value["revolute"]), str(value["rotation"]))


@dataclass(frozen=True)
class TrainSettings:
    """``train``: directions, seed, encoding, cross-validation, torch threads and the processes that refit the
    networks; the pose convention of the data (``robot.pose_convention``)."""

    directions: tuple[str, ...]
    seed: int
    encoding: Encoding
    cv_folds: int
    cv_rows: int
    fit_threads: int
    torch_threads: int
    network_workers: int
    pose_convention: str


def directions(params: Params) -> tuple[str, ...]:
    values = params.get("train.directions")
    if not isinstance(values, list) or not values or any(d not in DIRECTIONS for d in values):
        raise ConfigError("train.directions", values, f"a non-empty list drawn from {list(DIRECTIONS)}")
    return tuple(values)


def seed(params: Params) -> int:
    """``train.seed``: models, CV rows and every seeded subsample of the learning stages."""
    return params.integer("train.seed", minimum=0)


def training(params: Params) -> TrainSettings:
    convention = params.get("robot.pose_convention")
    if convention not in POSE_CONVENTIONS:
        raise ConfigError("robot.pose_convention", convention, f"one of {list(POSE_CONVENTIONS)}")
    return TrainSettings(
        directions(params),
        seed(params),
        encoding(params, "train.encoding"),
        params.integer("train.cv_folds", minimum=2),
        params.integer("train.cv_rows", minimum=10),
        params.integer("train.fit_threads", minimum=1),
        params.integer("train.torch_threads"),
        params.integer("train.network_workers", minimum=0),
        str(convention),
    )


@dataclass(frozen=True)
class Reported:
    """One entry of ``model.<family>.paper``: hyperparameter values (``values``) or search ranges
    (``search``) the paper reports for some components (``components``; all when absent) of some
    directions and DoFs, with where it says so (``source``)."""

    values: Mapping[str, object]
    search: Mapping[str, Mapping]
    source: str
    directions: tuple[str, ...]
    dofs: tuple[int, ...]
    components: tuple[str, ...] | None

    def matches(self, dof: int, direction: str, component: str) -> bool:
        return (
            dof in self.dofs
            and direction in self.directions
            and (self.components is None or component in self.components)
        )


@dataclass(frozen=True)
class FamilySettings:
    """``model.<family>``, one family as its conf file declares it: a label; ``estimator``, the callable
    (``_target_``, with fixed keyword arguments beside it) that Hydra's ``instantiate`` calls with the
    hyperparameters, ``n_outputs`` and ``seed`` (:func:`carmkin.learning.families.make_estimator`);
    ``network``: a torch network (CV folds pruned, refit in ensembles; ``epoch_cap``: its refit epochs capped
    by ``tuning.mlp_max_epochs.refit``, else its own ``max_epochs``); ``outputs``: ``per_component`` or
    ``multi`` (one estimator for every component of a direction); ``staged``: the tree count whose values
    one fit evaluates, or None; the trial budget of a
    ``tpe`` search (a ``grid`` is its own budget); hyperparameters held fixed with the source of each
    (``paper: ...`` or ``carmkin: ...``), the search space of the others, and what the paper reports
    (``paper``, applied in order)."""

    name: str
    label: str
    estimator: Mapping[str, object]
    network: bool
    epoch_cap: bool
    outputs: str
    staged: str | None
    n_trials: int
    sampler: str
    fixed: Mapping[str, object]
    sources: Mapping[str, str]
    search: Mapping[str, Mapping]
    paper: tuple[Reported, ...]


def reported(family: str, entries: object) -> tuple[Reported, ...]:
    """``model.<family>.paper``: named :class:`Reported` entries (a mapping, so that a shared recipe and its
    variants merge), each checked."""
    key = f"model.{family}.paper"
    if not isinstance(entries, Mapping):
        raise ConfigError(
            key, entries, "a mapping of named entries {values/search, source, directions, dofs, components}"
        )
    out = []
    for name, entry in entries.items():
        at = f"{key}.{name}"
        if not isinstance(entry, Mapping) or set(entry) - set(REPORTED_KEYS):
            raise ConfigError(at, entry, f"a mapping with keys drawn from {list(REPORTED_KEYS)}")
        values, search = dict(entry.get("values") or {}), dict(entry.get("search") or {})
        if not values and not search:
            raise ConfigError(at, entry, "values or search (what the paper reports)")
        check_search_space(family, search)
        if not isinstance(entry.get("source"), str) or not entry["source"].strip():
            raise ConfigError(f"{at}.source", entry.get("source"), "where the paper reports it (text)")
        out.append(
            Reported(
                values,
                search,
                entry["source"],
                _listed(entry, at, "directions", DIRECTIONS) or DIRECTIONS,
                _listed(entry, at, "dofs", tuple(DOF_CONFIGURATIONS)) or tuple(DOF_CONFIGURATIONS),
                _listed(entry, at, "components", POSE_COMPONENTS + JOINT_CODES),
            )
        )
    return tuple(out)


def _listed(entry: Mapping, at: str, field: str, allowed: tuple) -> tuple | None:
    """An entry's list ``field`` (None when absent), each item drawn from ``allowed``."""
    value = entry.get(field)
    if value is None:
        return None
    if not isinstance(value, list) or not value or any(v not in allowed for v in value):
        raise ConfigError(f"{at}.{field}", value, f"a non-empty list drawn from {list(allowed)}")
    return tuple(value)


def check_search_space(family: str, space: Mapping[str, Mapping]) -> None:
    """Refuse a malformed search space, naming the key."""
    for name, spec in space.items():
        key = f"model.{family}.search.{name}"
        kind = spec.get("type") if isinstance(spec, Mapping) else None
        if kind not in PARAM_TYPES:
            raise ConfigError(f"{key}.type", kind, f"one of {list(PARAM_TYPES)}")
        if kind == "categorical":
            if not spec.get("choices"):
                raise ConfigError(f"{key}.choices", spec.get("choices"), "a non-empty list")
            continue
        low, high = spec.get("low"), spec.get("high")
        if not isinstance(low, (int, float)) or not isinstance(high, (int, float)) or low > high:
            raise ConfigError(key, {"low": low, "high": high}, "numbers with low <= high")
        if spec.get("log") and low <= 0:
            raise ConfigError(f"{key}.low", low, "a number > 0 for a log-scale range")


def family(params: Params, name: str) -> FamilySettings:
    """``model.<name>``: one family, every key of :data:`FAMILY_KEYS` required (a family file takes the
    optional ones from ``conf/family/base.yaml``)."""
    key = f"model.{name}"
    spec = params.mapping(key, f"a mapping with the keys {list(FAMILY_KEYS)} (conf/model/{name}.yaml)")
    missing, unknown = sorted(set(FAMILY_KEYS) - set(spec)), sorted(set(spec) - set(FAMILY_KEYS))
    if missing or unknown:
        raise ConfigError(
            key,
            sorted(spec),
            f"exactly the keys {list(FAMILY_KEYS)} (missing {missing}, unknown {unknown}; "
            "start the family file with `defaults: [/family/base@_here_, _self_]`)",
        )
    estimator = params.mapping(f"{key}.estimator", "a mapping with _target_ (a callable's dotted path)")
    if not isinstance(estimator.get("_target_"), str) or not estimator["_target_"].strip():
        raise ConfigError(f"{key}.estimator._target_", estimator.get("_target_"), "a callable's dotted path")
    network, epoch_cap = params.get(f"{key}.network"), params.get(f"{key}.epoch_cap")
    for name_, flag in (("network", network), ("epoch_cap", epoch_cap)):
        if not isinstance(flag, bool):
            raise ConfigError(f"{key}.{name_}", flag, "true or false")
    outputs = params.get(f"{key}.outputs")
    if outputs not in OUTPUTS:
        raise ConfigError(f"{key}.outputs", outputs, f"one of {list(OUTPUTS)}")
    staged = params.get(f"{key}.staged")
    if staged is not None and not isinstance(staged, str):
        raise ConfigError(f"{key}.staged", staged, "null or the name of a tree-count hyperparameter")
    sampler = params.get(f"{key}.sampler")
    if sampler not in SAMPLERS:
        raise ConfigError(f"{key}.sampler", sampler, f"one of {list(SAMPLERS)}")
    search = params.mapping(f"{key}.search", "a mapping of hyperparameter name to range")
    check_search_space(name, search)
    paper = reported(name, params.get(f"{key}.paper"))
    continuous = [n for n, entry in search.items() if entry["type"] == "float"]
    continuous += [n for entry in paper for n, e in entry.search.items() if e["type"] == "float"]
    if sampler == "grid" and continuous:
        raise ConfigError(
            f"{key}.search.{continuous[0]}",
            dict(search.get(continuous[0], {})),
            "an int range or categorical choices (a grid needs discrete values; or sampler: tpe)",
        )
    fixed = params.mapping(f"{key}.fixed", "a mapping of hyperparameter name to value")
    if outputs == "multi" and (search or any(entry.search for entry in paper)):
        raise ConfigError(
            f"{key}.search", sorted(search), "nothing to tune for outputs: multi (one set of values)"
        )
    declared = {*fixed, *(n for entry in paper for n in entry.values)}
    if network and not epoch_cap and "max_epochs" not in declared:
        raise ConfigError(
            f"{key}.fixed.max_epochs", None, "an epoch budget of its own where epoch_cap is false"
        )
    return FamilySettings(
        name,
        params.text(f"{key}.label"),
        estimator,
        network,
        epoch_cap,
        str(outputs),
        staged,
        params.integer(f"{key}.n_trials"),
        str(sampler),
        fixed,
        fixed_sources(params, name, fixed),
        search,
        paper,
    )


def fixed_sources(params: Params, name: str, fixed: Mapping[str, object]) -> dict[str, str]:
    """``model.<name>.sources``: where each fixed value comes from, exactly the fixed keys, each text starting
    with one of :data:`SOURCE_KINDS`."""
    key = f"model.{name}.sources"
    sources = params.mapping(key, "a mapping of fixed hyperparameter name to its source")
    missing, unknown = sorted(set(fixed) - set(sources)), sorted(set(sources) - set(fixed))
    if missing or unknown:
        raise ConfigError(
            key,
            sorted(sources),
            f"a source for exactly the fixed values (missing {missing}, not fixed {unknown})",
        )
    for hp, text in sources.items():
        if (
            not isinstance(text, str)
            or not text.startswith(SOURCE_KINDS)
            or not text.split(":", 1)[1].strip()
        ):
            raise ConfigError(
                f"{key}.{hp}", text, f"a text starting with {' or '.join(map(repr, SOURCE_KINDS))}"
            )
    return {hp: str(text) for hp, text in sources.items()}


def families(params: Params) -> dict[str, FamilySettings]:
    """``model``: the trained families (the ``model`` defaults list of ``conf/config.yaml``)."""
    models = params.get("model")
    if not isinstance(models, Mapping) or not models:
        raise ConfigError("model", models, "a mapping of one or more families (config group model/)")
    return {name: family(params, name) for name in models}


@dataclass(frozen=True)
class Heartbeat:
    """``tuning.heartbeat``: how a running trial shows that its worker lives, and how often a trial
    whose worker died is queued again."""

    interval_s: int
    grace_period_s: int
    retries: int


@dataclass(frozen=True)
class TuningSettings:
    """``tuning``: where studies live, a profile's caps on every family's TPE budget and on every grid's
    points (None: none), the study timeout and the MLP epoch caps in CV and in the refit (per DoF)."""

    storage: str
    heartbeat: Heartbeat
    timeout_s: float | None
    max_trials: int | None
    max_grid_points: int | None
    cv_epochs: int
    refit_epochs: Mapping[int, int]


def tuning(params: Params) -> TuningSettings:
    timeout = params.get("tuning.timeout_s")
    if timeout is not None:
        timeout = params.number("tuning.timeout_s")
    caps = {}
    for key in ("tuning.max_trials", "tuning.max_grid_points"):
        caps[key] = None if params.get(key) is None else params.integer(key)
    interval = params.integer("tuning.heartbeat.interval_s")
    grace = params.integer("tuning.heartbeat.grace_period_s")
    if grace <= interval:
        raise ConfigError(
            "tuning.heartbeat.grace_period_s", grace, f"an integer > tuning.heartbeat.interval_s ({interval})"
        )
    return TuningSettings(
        params.text("tuning.storage"),
        Heartbeat(interval, grace, params.integer("tuning.heartbeat.retries", minimum=0)),
        timeout,
        caps["tuning.max_trials"],
        caps["tuning.max_grid_points"],
        params.integer("tuning.mlp_max_epochs.cv"),
        refit_epochs(params),
    )


def refit_epochs(params: Params) -> dict[int, int]:
    """``tuning.mlp_max_epochs.refit``: the MLP epoch cap of the refit, one integer for every DoF or a
    mapping ``dofN: epochs`` (a DoF it leaves out is refused where it is trained: :func:`refit_cap`)."""
    key = "tuning.mlp_max_epochs.refit"
    value = params.get(key)
    if not isinstance(value, Mapping):
        epochs = params.integer(key)
        return {d: epochs for d in DOF_CONFIGURATIONS}
    unknown = [k for k in value if k not in {f"dof{d}" for d in DOF_CONFIGURATIONS}]
    if unknown:
        raise ConfigError(f"{key}.{unknown[0]}", value[unknown[0]], f"keys dof{list(DOF_CONFIGURATIONS)}")
    return {int(k[3:]): params.integer(f"{key}.{k}") for k in value}


def refit_cap(tuning: TuningSettings, dof: int) -> int:
    """The refit's MLP epoch cap at ``dof``, or ConfigError naming the missing key."""
    if dof not in tuning.refit_epochs:
        raise ConfigError(
            f"tuning.mlp_max_epochs.refit.dof{dof}",
            None,
            "an epoch cap for every trained DoF (an integer >= 1)",
        )
    return tuning.refit_epochs[dof]


#: The fits :func:`epoch_cap` knows: a study's cross-validation folds, the refit on the training rows.
FITS = ("cv", "refit")


def epoch_cap(family: FamilySettings, tuning: TuningSettings, dof: int, fit: str) -> dict | None:
    """The epoch rule, in one place: the ``max_epochs`` a fit of ``family`` at ``dof`` runs with and where it
    comes from (``{"value", "source"}``), or None where the family's own hyperparameters decide (not a
    network; a refit of a family with ``epoch_cap: false``). CV folds: ``tuning.mlp_max_epochs.cv``; the
    refit: ``tuning.mlp_max_epochs.refit`` at ``dof`` (the paper's source where the paper gives that very
    value)."""
    if fit not in FITS:
        raise UnknownChoiceError("fit", fit, FITS)
    if not family.network:
        return None
    if fit == "cv":
        return {"value": tuning.cv_epochs, "source": "carmkin: tuning.mlp_max_epochs.cv"}
    if not family.epoch_cap:
        return None
    epochs = refit_cap(tuning, dof)
    reported = [entry for entry in family.paper if "max_epochs" in entry.values and dof in entry.dofs]
    if reported and reported[-1].values["max_epochs"] == epochs:
        return {"value": epochs, "source": f"paper: {reported[-1].source}"}
    budget = f"the paper's {reported[-1].values['max_epochs']} epochs" if reported else "the family's epochs"
    source = f"carmkin: tuning.mlp_max_epochs.refit.dof{dof} caps {budget} (the run's budget)"
    return {"value": epochs, "source": source}


@dataclass(frozen=True)
class HeadlineSettings:
    """``headline``: the DoF and families whose test cells are rerun over more seeds (split and model),
    with carmkin's own encodings, the DoF whose MLPs are refit with ``dof``'s epoch cap, and the tree counts
    of the trained boosters' test curve."""

    dof: int
    families: tuple[str, ...]
    seeds: tuple[int, ...]
    own_encoding: Encoding
    epoch_cap_dof: int
    trees: tuple[int, ...]


def headline(params: Params, trained: tuple[str, ...]) -> HeadlineSettings:
    pipeline = dofs(params)
    at = {}
    for name in ("dof", "epoch_cap_dof"):
        value = params.get(f"headline.{name}")
        if value not in pipeline:
            raise ConfigError(f"headline.{name}", value, f"one of the pipeline's dofs {pipeline}")
        at[name] = int(value)
    families_ = params.get("headline.families")
    if not isinstance(families_, list) or not families_ or any(f not in trained for f in families_):
        raise ConfigError("headline.families", families_, f"a non-empty list drawn from {list(trained)}")
    seeds = params.get("headline.seeds")
    if (
        not isinstance(seeds, list)
        or any(isinstance(v, bool) or not isinstance(v, int) or v < 0 for v in seeds)
        or len(set(seeds)) != len(seeds)
        or seed(params) in seeds
    ):
        raise ConfigError(
            "headline.seeds", seeds, f"a list of distinct integers >= 0 besides train.seed ({seed(params)})"
        )
    return HeadlineSettings(
        at["dof"],
        tuple(families_),
        tuple(seeds),
        encoding(params, "headline.own_encoding"),
        at["epoch_cap_dof"],
        tree_counts(params, "headline.trees"),
    )


def tree_counts(params: Params, key: str) -> tuple[int, ...]:
    """An increasing list of tree counts >= 1 at ``key`` (``headline.trees``, ``explain.trees``)."""
    trees = params.get(key)
    if (
        not isinstance(trees, list)
        or not trees
        or any(isinstance(k, bool) or not isinstance(k, int) or k < 1 for k in trees)
        or sorted(set(trees)) != trees
    ):
        raise ConfigError(key, trees, "an increasing list of integers >= 1")
    return tuple(trees)


@dataclass(frozen=True)
class ExplainDataset:
    """One of ``explain.datasets``: a dataset of ``n_free`` free samples at ``explain.dof`` drawn by
    ``sampling``, labelled and split as the pipeline's (``n_free: profile``: the profile's size), on which
    ``explain.families`` are refit in ``directions``."""

    name: str
    sampling: Sampling
    n_free: int
    directions: tuple[str, ...]


@dataclass(frozen=True)
class ExplainSettings:
    """``explain``: the DoF and boosting family of the tree curve (test and train MAE of the first k trees
    of one fit, for each k of ``trees``, of the FK components ``tree_components``); the datasets of
    ``datasets`` at that DoF (``families`` refit on each with their chosen hyperparameters); the regular
    lattice (``lattice_levels`` values per joint) of the ``lattice_rows`` configurations on which PCA's kept
    components are counted; the variance share PCA keeps, and the seed of the lattice draw and the refits;
    the boosting family's models against the paper's exact-split booster on ``booster_rows`` training rows
    with ``booster_seeds`` seeds."""

    dof: int
    family: str
    trees: tuple[int, ...]
    tree_components: tuple[str, ...]
    datasets: tuple[ExplainDataset, ...]
    families: tuple[str, ...]
    lattice_levels: int
    lattice_rows: int
    pca_variance: float
    seed: int
    booster_rows: int
    booster_seeds: int


def explain_datasets(params: Params, dof: int) -> tuple[ExplainDataset, ...]:
    """``explain.datasets``: name -> its sampling's keys and ``n_free`` (a count, or ``profile``)."""
    table = params.mapping("explain.datasets", "a mapping from dataset name to its sampling and n_free")
    datasets = []
    for name in table:
        key = f"explain.datasets.{name}"
        size = params.get(f"{key}.n_free")
        n_free = params.integer(f"generate.n_free.dof{dof}" if size == "profile" else f"{key}.n_free")
        directions = params.get(f"{key}.directions")
        if not isinstance(directions, list) or not directions or any(d not in DIRECTIONS for d in directions):
            allowed = f"a non-empty list drawn from {list(DIRECTIONS)}"
            raise ConfigError(f"{key}.directions", directions, allowed)
        chosen = tuple(d for d in DIRECTIONS if d in directions)
        datasets.append(ExplainDataset(str(name), sampling(params, key), n_free, chosen))
    return tuple(datasets)


def explain(params: Params, trained: Mapping[str, FamilySettings]) -> ExplainSettings:
    pipeline = dofs(params)
    dof = params.get("explain.dof")
    if dof not in pipeline:
        raise ConfigError("explain.dof", dof, f"one of the pipeline's dofs {pipeline}")
    family_ = params.get("explain.family")
    staged = [name for name, f in trained.items() if f.staged is not None and "booster" in f.fixed]
    if family_ not in staged:
        allowed = f"a trained boosting family (a staged tree count and a fixed booster): {staged}"
        raise ConfigError("explain.family", family_, allowed)
    trees = tree_counts(params, "explain.trees")
    curved = params.get("explain.tree_components")
    if not isinstance(curved, list) or not curved or any(c not in POSE_COMPONENTS for c in curved):
        allowed = f"a non-empty list drawn from {list(POSE_COMPONENTS)}"
        raise ConfigError("explain.tree_components", curved, allowed)
    refit = params.get("explain.families")
    if not isinstance(refit, list) or not refit or any(f not in trained for f in refit):
        allowed = f"a non-empty list drawn from {list(trained)}"
        raise ConfigError("explain.families", refit, allowed)
    return ExplainSettings(
        int(dof),
        str(family_),
        tuple(trees),
        tuple(c for c in POSE_COMPONENTS if c in curved),
        explain_datasets(params, int(dof)),
        tuple(refit),
        params.integer("explain.lattice_levels", minimum=2),
        params.integer("explain.lattice_rows"),
        params.fraction("explain.pca_variance"),
        params.integer("explain.seed", minimum=0),
        params.integer("explain.booster_rows", minimum=10),
        params.integer("explain.booster_seeds", minimum=2),
    )
