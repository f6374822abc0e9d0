"""The composed configuration: Hydra composes ``conf/`` into ``params.yaml``; stages read and check it.

There is one source of truth: ``conf/``. ``params.yaml`` is its composition with the
default choices (``carmkin params`` writes it; DVC rewrites it on ``dvc exp run -S``), and
every stage reads ``params.yaml`` through :func:`load_params`, never Hydra defaults, and
turns it into typed settings (:mod:`carmkin.settings`).
"""

from __future__ import annotations

import copy
import functools
from collections.abc import Sequence
from pathlib import Path

import yaml

from carmkin import settings
from carmkin.errors import ConfigError
from carmkin.learning import settings as learning
from carmkin.planning.settings import plan_stage, planning

PARAMS_FILE = "params.yaml"
CONF_DIR = "conf"


def project_root(start: Path | None = None) -> Path:
    """The nearest folder at or above ``start`` (default: cwd) holding ``conf/config.yaml``."""
    here = (start or Path.cwd()).resolve()
    for folder in (here, *here.parents):
        if (folder / CONF_DIR / "config.yaml").is_file():
            return folder
    raise ConfigError("conf", str(here), "run inside a carmkin project (a folder with conf/config.yaml)")


def installed_conf() -> Path | None:
    """``conf/`` of the checkout this package is installed from (``make setup`` installs it editable)."""
    candidate = Path(__file__).resolve().parents[2] / CONF_DIR
    return candidate if (candidate / "config.yaml").is_file() else None


def user_params(params_path: Path) -> tuple[dict, str]:
    """The params of a command run by a user, and where they come from: ``params_path`` if it exists, else
    the composition of ``conf/`` of the project around the working directory, else of the checkout carmkin is
    installed from (the same settings in every folder). Read once per process and source (a verb and the
    command line both ask); each call makes their DoF configurations the registered ones."""
    source = params_path.resolve()
    stat = source.stat() if source.is_file() else None
    key = (str(source), stat.st_mtime_ns, stat.st_size) if stat else (str(source), str(Path.cwd().resolve()))
    params, where = _user_params(key, params_path)
    settings.dof_configurations(settings.Params(params))
    return copy.deepcopy(params), where


@functools.lru_cache(maxsize=8)
def _user_params(key: tuple, params_path: Path) -> tuple[dict, str]:
    if params_path.is_file():
        return load_params(params_path), str(params_path)
    try:
        return compose([]), f"conf/ of {project_root()} (no {params_path})"
    except ConfigError:
        installed = installed_conf()
        if installed is None:
            raise ConfigError(
                str(params_path),
                None,
                "file not found, and no conf/ here or beside the installed carmkin: "
                "pass --params or run inside a carmkin checkout",
            ) from None
        return compose(
            [], installed
        ), f"conf/ of the installed carmkin, {installed.parent} (no {params_path})"


def compose(overrides: Sequence[str] = (), conf_dir: Path | None = None) -> dict:
    """Compose ``conf/config.yaml`` with Hydra's compose API and optional overrides; return a plain dict."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.errors import HydraException
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    conf_dir = (conf_dir or project_root() / CONF_DIR).resolve()
    try:
        with initialize_config_dir(version_base="1.3", config_dir=str(conf_dir)):
            cfg = hydra_compose("config", overrides=list(overrides))
        return OmegaConf.to_container(cfg, resolve=True)  # type: ignore[return-value]
    except (HydraException, OmegaConfBaseException) as exc:
        problem = " ".join(str(exc).split())
        raise ConfigError(f"overrides of {conf_dir}", list(overrides), problem) from None


def dump(params: dict) -> str:
    """params as YAML text, in the key order of the composition."""
    return yaml.safe_dump(params, sort_keys=False, default_flow_style=False)


def load_params(path: str | Path = PARAMS_FILE) -> dict:
    """Read the composed ``params.yaml`` and check it; raise ConfigError naming the first bad key."""
    path = Path(path)
    if path.is_dir():
        raise ConfigError(str(path), None, "a folder; give the params file (params.yaml)")
    if not path.is_file():
        raise ConfigError(str(path), None, "file not found; compose it from conf/ with `carmkin params`")
    data = path.read_bytes()
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise ConfigError(
            str(path), None, f"UTF-8 text (line {line} has the byte 0x{data[exc.start]:02x})"
        ) from None
    try:
        params = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        problem = " ".join(str(exc).split())
        raise ConfigError(str(path), None, f"YAML, as `carmkin params` writes it ({problem})") from None
    validate(params)
    return params


def validate(raw: object) -> None:
    """Build every section once; raise ConfigError (key, value, what is allowed) on the first problem."""
    check_sections(settings.Params(raw))


def check_sections(params: settings.Params) -> None:
    """:func:`validate` on ``params`` (whose ``read`` then holds every key the sections read); first its DoF
    configurations become the ones every layer uses."""
    settings.dof_configurations(params)
    pipeline_dofs = settings.dofs(params)
    settings.solver(params)  # before generation, which reads two of its keys
    for dof in pipeline_dofs:
        settings.generation(params, dof)
    settings.dataset_sizes(params)
    settings.split(params)
    learning.families(params)
    tuning = learning.tuning(params)
    for dof in pipeline_dofs:
        learning.refit_cap(tuning, dof)
    learning.training(params)  # headline: checked by its stage (a one-DoF sandbox or a sweep job has none)
    settings.evaluate(params)
    settings.robustness(params)
    settings.domain(params)
    settings.interpret(params)
    settings.revalidate(params)
    settings.assess(params)
    settings.baseline(params)
    settings.tracking(params)
    planning(params)
    plan_stage(params)
