"""Shared fixtures: robots per DoF, the project root, the smoke pipeline in a sandbox copy, and real servers
(a throw-away PostgreSQL cluster, an MLflow tracking server on it)."""

from __future__ import annotations

import functools
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from carmkin.config import compose
from carmkin.kinematics.robot import CarmTable
from carmkin.learning.settings import FamilySettings, families
from carmkin.settings import Params, SolverSettings, solver

ROOT = Path(__file__).resolve().parents[1]
IK_PREFERRED = {"CL": 0.0, "CV": 0.23, "CH": 0.075, "TV": 0.18, "TL": 0.35, "TT": 0.0}
IK_WEIGHTS = {"CL": 1.0, "CV": 1.0, "CH": 1.0, "TV": 10.0, "TL": 10.0, "TT": 10.0}


def rule_from_configurations(robot: CarmTable, resolver, q):
    """The rule's q_ik of configurations q as the dataset's labels were computed before the closed form:
    q's revolute joints, Pinocchio's translation Jacobian at q, the resolver's QP; (q_ik, ok)."""
    import numpy as np

    q = np.atleast_2d(q)
    if resolver.redundancy <= 0:
        return q.copy(), np.ones(len(q), dtype=bool)
    jac = np.stack([robot.translation_jacobian(qi)[:, resolver.prismatic] for qi in q])
    x, ok = resolver.minimise(jac, np.einsum("nij,nj->ni", jac, q[:, resolver.prismatic]))
    q_ik = q.copy()
    q_ik[:, resolver.prismatic] = np.where(ok[:, None], x, np.nan)
    return q_ik, ok


def configured(*overrides: str) -> Params:
    """The params of conf/ composed with ``overrides``, as a stage reads them."""
    return Params(compose(list(overrides), conf_dir=ROOT / "conf"))


#: Every family conf/model/ declares, per protocol (the paper's files carry the prefix ``paper_``).
FAMILY_FILES = {
    "carmkin": "ridge,knn,rf,gbm,mlp_small,mlp,mlp_pca,ridge_kin",
    "paper": "paper_ridge,paper_knn,paper_rf,paper_gbm,paper_mlp_small,paper_mlp,paper_mlp_pca,"
    "paper_mlp_small_multi,paper_mlp_multi,paper_mlp_pca_multi",
}


@functools.cache
def declared_families(protocol: str = "carmkin") -> dict[str, FamilySettings]:
    """The families as ``conf/model/`` declares them under ``protocol`` (carmkin's, or the paper's)."""
    return families(configured(f"protocol={protocol}", f"model=[{FAMILY_FILES[protocol]}]"))


def solver_settings() -> SolverSettings:
    """``ik_solver`` as conf/ sets it."""
    return solver(configured())


#: The modules that take longest (seconds of module on 2 cores), in the order `make test` hands them out
#: (`--dist loadfile --no-loadscope-reorder`: a worker takes the next module when its own is almost done): the
#: smoke pipeline (about 420 s) on one worker, the scale-out (230) and reliability (130) modules on the other,
#: the short modules last, so that neither worker is left with a long module while the other idles.
LONGEST_MODULES = (
    "test_pipeline.py",
    "test_scaleout.py",
    "test_reliability.py",
    "test_cli.py",
    "test_planning.py",
    "test_readme.py",
    "test_ik.py",
    "test_show.py",
    "test_models.py",
    "test_architecture.py",
)


def pytest_collection_modifyitems(items):
    """The longest modules first (the smoke pipeline's above all): the other worker runs the rest beside
    them."""
    rank = {name: k for k, name in enumerate(LONGEST_MODULES)}
    items.sort(key=lambda item: rank.get(item.path.name, len(LONGEST_MODULES)))


@pytest.fixture(scope="session")
def robots() -> dict[int, CarmTable]:
    return {dof: CarmTable(dof) for dof in (5, 6, 7, 8, 9)}


@pytest.fixture(scope="session")
def cli_robots() -> dict[int, CarmTable]:
    """The robots as ``carmkin fk/ik/show`` build them from the project's params.yaml (its convention)."""
    from carmkin.config import compose

    convention = compose([])["robot"]["pose_convention"]
    return {dof: CarmTable(dof, pose_convention=convention) for dof in (5, 6, 7, 8, 9)}


def tool_env() -> dict[str, str]:
    """Environment for subprocesses: this interpreter's bin folder first on PATH, no outside MLflow URI."""
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env.pop("MLFLOW_TRACKING_URI", None)
    env["MPLBACKEND"] = "Agg"
    return env


def kill_tree(pid: int) -> None:
    """Kill process ``pid`` and every process below it (a ``dvc repro`` and its stages), and reap them."""
    import psutil

    try:
        root = psutil.Process(pid)
        family = [root, *root.children(recursive=True)]
    except psutil.NoSuchProcess:
        return
    for process in family:
        try:
            process.kill()
        except psutil.NoSuchProcess:
            pass
    psutil.wait_procs(family, timeout=30)


#: How long one command of a test may run (the smoke pipeline's fixture passes its own, longer deadline).
TOOL_TIMEOUT_S = 900
#: The smoke pipeline's deadline (it took 9 to 15 minutes beside the other tests).
SMOKE_TIMEOUT_S = 2400


def run_tool(
    args: list[str], cwd: Path, timeout: float = TOOL_TIMEOUT_S, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess:
    """Run a command (environment: :func:`tool_env` plus ``env``), failing the test with its output if it
    exits non-zero, or, killed with every process below it, if it runs past ``timeout`` s."""
    process = subprocess.Popen(
        args,
        cwd=cwd,
        env={**tool_env(), **(env or {})},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        stdout, stderr = process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        kill_tree(process.pid)
        stdout, stderr = process.communicate()
        pytest.fail(f"{' '.join(args)} ran past {timeout} s (killed)\nstderr:\n{stderr[-4000:]}")
    except BaseException:  # the test's own timeout, Ctrl-C: nothing left running
        kill_tree(process.pid)
        raise
    if process.returncode != 0:
        pytest.fail(
            f"{' '.join(args)} exited {process.returncode}\nstdout:\n{stdout[-4000:]}\n"
            f"stderr:\n{stderr[-4000:]}"
        )
    return subprocess.CompletedProcess(args, process.returncode, stdout, stderr)


@pytest.fixture(autouse=True)
def nothing_left_running():
    """After every test, passed or failed, every process it started (a child of this worker that was not
    there before it, with everything below it) is killed: a failing or timed-out test leaves nothing running.
    Processes of module and session fixtures (servers, the background pipeline) started before it."""
    import psutil

    me = psutil.Process()
    before = {child.pid for child in me.children()}
    yield
    for child in me.children():
        if child.pid not in before:
            kill_tree(child.pid)


@pytest.fixture(scope="session")
def coarse_example(tmp_path_factory) -> Path:
    """A coarse copy (6 mm voxels) of DiffDRR's example chest CT, made here, as NIfTI: the tests' real
    patient."""
    from carmkin.imaging.volume import load_ct
    from tests.phantoms import write_nifti

    coarse = load_ct("example", max_mib=1024).resampled(6.0)
    return write_nifti(tmp_path_factory.mktemp("ct") / "chest_6mm.nii.gz", coarse.hu, coarse.affine)


@pytest.fixture(scope="module")
def postgres():
    """A throw-away PostgreSQL cluster (tests/postgres.py) for the module's tests."""
    from tests.postgres import PostgresCluster

    cluster = PostgresCluster()
    yield cluster
    cluster.stop()


@pytest.fixture(scope="module")
def mlflow_server(postgres, tmp_path_factory):
    """``mlflow server`` on a PostgreSQL database of ``postgres``, artifacts in a temporary folder."""
    from tests.postgres import MlflowServer

    folder = tmp_path_factory.mktemp("mlflow-server")
    server = MlflowServer(
        postgres.url(postgres.createdb("mlflow")), folder / "artifacts", tool_env(), folder / "log"
    )
    yield server
    server.stop()


def start(args, cwd, env: dict[str, str] | None = None, log: Path | None = None) -> subprocess.Popen:
    """A Python script or a command on PATH (``carmkin``) whose output goes to ``log`` (default
    ``<script>.log`` in ``cwd``): a pipe nobody reads would block it once full."""
    log = log or cwd / f"{Path(args[0]).stem}.log"
    command = [sys.executable, *args] if args[0].endswith(".py") else list(args)
    with open(log, "w") as sink:  # the child keeps its own descriptor
        process = subprocess.Popen(
            command,
            cwd=cwd,
            env={**tool_env(), **(env or {})},
            stdout=sink,
            stderr=subprocess.STDOUT,
            text=True,
        )
    process.log = log
    return process


def output(process) -> str:
    return process.log.read_text()


def wait_for(condition, timeout: float, what: str, process=None, interval: float = 0.2) -> None:
    """Poll ``condition`` every ``interval`` s; fail on timeout, or at once with its output if ``process``
    exited. A condition that starts a process (a CLI) takes a longer interval: each poll costs CPU."""
    deadline = time.monotonic() + timeout
    while not condition():
        if process is not None and process.poll() is not None:
            pytest.fail(f"the process exited {process.returncode} before {what}:\n{output(process)[-4000:]}")
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout} s waiting for {what}")
        time.sleep(interval)


#: The smoke pipeline of the tests: the smoke profile at 9 DoF alone (the redundant configuration, and the
#: headline's, explain's and interpret's), its headline's epoch-cap comparison there too. 5 DoF runs end to
#: end in the suite's smaller projects: up to evaluate@5 on PostgreSQL (tests/test_scaleout.py), through DVC's
#: queue and with SIGTERM mid-training (tests/test_reliability.py), `dvc exp run` (tests/test_fresh_runs.py);
#: `make smoke` runs both DoFs.
SMOKE_OVERRIDES = ["profile=smoke", "dofs=[9]", "headline.epoch_cap_dof=9"]
#: What the second from-scratch run reproduces (tests/test_pipeline.py compares it with smoke_project).
SECOND_RUN_TARGETS = ["evaluate@9"]
#: The families the second run trains (each family's studies and refits do not depend on the others; checked
#: with four: every metric of theirs identical to the full run's): the paper's headline boosting and the
#: simplest, a fraction of the full list's training. Under the paper protocol: conf/model/paper_*.yaml.
SECOND_RUN_FAMILIES = ["ridge", "gbm"]
#: A family added by one conf file and no code (the second run trains it beside SECOND_RUN_FAMILIES): a
#: scikit-learn decision tree, tuned on a grid.
ADDED_FAMILY = "tree"
ADDED_FAMILY_CONF = """# @package model.tree
defaults: [/family/base@_here_, _self_]
label: Decision tree (scikit-learn)
estimator:
  _target_: carmkin.learning.families.standardized
  regressor: sklearn.tree.DecisionTreeRegressor
  seed_argument: random_state
  per_output: false
sampler: grid
search:
  max_depth: {type: categorical, choices: [4, 8]}
  min_samples_leaf: {type: categorical, choices: [1, 4]}
"""


@pytest.fixture(scope="session")
def second_run(tmp_path_factory) -> dict:
    """A second fresh smoke sandbox whose `dvc repro` of SECOND_RUN_TARGETS starts in the background,
    so that it runs beside the smoke pipeline (on the CPU the other test worker leaves idle)."""
    from carmkin.cli.sandbox import make_sandbox

    families = (
        "model=[" + ",".join([*(f"paper_{family}" for family in SECOND_RUN_FAMILIES), ADDED_FAMILY]) + "]"
    )
    folder = tmp_path_factory.mktemp("second") / "project"
    added = {f"conf/model/{ADDED_FAMILY}.yaml": ADDED_FAMILY_CONF}
    project = make_sandbox(folder, [*SMOKE_OVERRIDES, families], root=ROOT, files=added)
    log = project.parent / "dvc-repro.log"
    with open(log, "w") as sink:
        process = subprocess.Popen(
            ["dvc", "repro", *SECOND_RUN_TARGETS],
            cwd=project,
            env=tool_env(),
            stdout=sink,
            stderr=subprocess.STDOUT,
        )
    yield {"project": project, "process": process, "log": log}
    kill_tree(process.pid)


@pytest.fixture(scope="session")
def smoke_project(tmp_path_factory, second_run) -> Path:
    """A sandbox copy of the project on the smoke profile after a real `dvc repro`.

    ``CARMKIN_SMOKE_PROJECT=/path`` reuses such a copy (made by `carmkin sandbox DEST` with SMOKE_OVERRIDES
    and `dvc repro` there) instead of building one: for iterating on the end-to-end tests.
    """
    from carmkin.cli.sandbox import make_sandbox

    if os.environ.get("CARMKIN_SMOKE_PROJECT"):
        return Path(os.environ["CARMKIN_SMOKE_PROJECT"]).resolve()

    dest = make_sandbox(tmp_path_factory.mktemp("smoke") / "project", SMOKE_OVERRIDES, root=ROOT)
    run_tool(["dvc", "repro"], cwd=dest, timeout=SMOKE_TIMEOUT_S)
    return dest
