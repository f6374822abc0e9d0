"""The DoF configurations are conf/'s (`robot.configurations`): one added there alone runs through the verbs
and the dataset, one that breaks what the code assumes is refused naming the assumption."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from carmkin.choices import DOF_CONFIGURATIONS, register_configurations
from carmkin.cli.main import main
from carmkin.config import compose, load_params
from carmkin.data.generation import generate, summarise
from carmkin.kinematics.robot import CarmTable
from carmkin.settings import Params, generation
from tests.conftest import ROOT

#: A configuration conf/ does not have: the vertical column and the three revolute joints.
FOUR_DOF = "+robot.configurations.dof4=[CV,CW,CT,CO]"


@pytest.fixture
def conf_configurations():
    """conf/'s configurations registered again after the test (a test-only one must not leak)."""
    yield
    register_configurations(compose([], conf_dir=ROOT / "conf")["robot"]["configurations"])


def test_the_registered_configurations_are_conf_s(conf_configurations):
    conf = compose([], conf_dir=ROOT / "conf")["robot"]["configurations"]
    assert {f"dof{d}": list(codes) for d, codes in DOF_CONFIGURATIONS.items()} == conf
    assert DOF_CONFIGURATIONS[5] == ("CV", "CW", "CH", "CT", "CO")  # the paper's section 3.1
    assert DOF_CONFIGURATIONS[7] == ("CL", "CV", "CW", "CH", "CT", "CO", "TT")


def test_a_configuration_added_in_conf_alone_runs_through_fk_ik_and_a_dataset(tmp_path, conf_configurations):
    """A 4-DoF set added by one override and no code: `carmkin params` writes it, `fk` and the exact `ik` run
    on it (every pose solved to 1e-6 mm), and a dataset of it holds its four joints and none other."""
    params = tmp_path / "params.yaml"
    register_configurations(compose([], conf_dir=ROOT / "conf")["robot"]["configurations"])
    assert 4 not in DOF_CONFIGURATIONS
    assert main(["params", "--output", str(params), FOUR_DOF, "+generate.n_free.dof4=40"]) == 0
    robot = CarmTable(4)
    assert robot.codes == ("CV", "CW", "CT", "CO") and robot.nq == 4
    q = robot.sample_uniform(np.random.default_rng(3), 20)
    joints, poses, solved = (tmp_path / f"{name}.csv" for name in ("joints", "poses", "solved"))
    pd.DataFrame(robot.from_si(q), columns=list(robot.codes)).to_csv(joints, index=False)
    register_configurations(compose([], conf_dir=ROOT / "conf")["robot"]["configurations"])  # the verbs
    args = ["--dof", "4", "--params", str(params), "--no-progress"]  # register it from --params themselves
    assert main(["fk", "--input", str(joints), "--output", str(poses), *args]) == 0
    assert main(["ik", "--input", str(poses), "--output", str(solved), *args, "--patient", "none"]) == 0
    answer = pd.read_csv(solved)
    assert (answer["status"] != "unreachable").all() and (answer["pos_err_mm"] < 1e-6).all()
    assert np.allclose(robot.to_si(answer[list(robot.codes)].to_numpy()), q, atol=1e-9)
    settings = generation(Params(load_params(params)), 4)
    dataset = generate(settings, progress=False)
    assert summarise(dataset, settings)["joints"] == ["CV", "CW", "CT", "CO"]
    free = dataset.frame[dataset.frame["label"] == "free"]
    assert len(free) == 40 and not {"CL", "CH", "TV", "TL", "TT"} & set(free.columns)
    assert {"CV", "CW", "CT", "CO"} <= set(free.columns)
    assert (free["ik_status"] == "ok").all()


@pytest.mark.parametrize(
    ("override", "said"),
    [
        ("+robot.configurations.dof4=[CV,CH,CT,CO]", "every revolute joint ['CW', 'CT', 'CO']"),
        ("+robot.configurations.dof3=[CW,CT,CO]", "at least one prismatic joint"),
        ("+robot.configurations.dof4=[CV,CW,CT]", "a list of 4 different joint codes"),
        ("+robot.configurations.dof4=[CW,CV,CT,CO]", "file column order"),
        ("+robot.configurations.dof4=[CV,CW,CT,XY]", "unknown joint code"),
        ("+robot.configurations.six=[CL,CV,CW,CH,CT,CO]", "a key dof<N>"),
        ("~robot.configurations.dof9", "the largest configuration holds every joint"),
    ],
)
def test_a_configuration_that_breaks_an_assumption_is_refused_naming_it(tmp_path, capsys, override, said):
    before = dict(DOF_CONFIGURATIONS)
    params = tmp_path / "params.yaml"
    with pytest.raises(SystemExit) as exit_info:
        main(["params", "--output", str(params), override])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert said in err and "robot.configurations" in err and "Traceback" not in err, err
    assert not params.exists() and DOF_CONFIGURATIONS == before
