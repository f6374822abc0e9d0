"""Views aimed at anatomy and views placed where they are free: a view aimed at a structure centres it on the
detector (checked through the geometry file against a centroid computed here from the label map), a view aimed
at a point puts the isocentre there, and a view refused as impossible has no position that keeps the margin in
a dense sample the test draws itself."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from carmkin.cli.main import main
from carmkin.imaging.volume import example_files
from carmkin.kinematics.collision import CollisionChecker
from tests.conftest import configured


def test_a_view_aimed_at_a_structure_puts_its_centroid_at_the_detector_centre(tmp_path):
    import nibabel as nib

    views = tmp_path / "views.csv"
    pd.DataFrame({"view": ["AP", "LAO30"], "target": ["vertebrae_T8", "heart"]}).to_csv(views, index=False)
    out, geometry = tmp_path / "aimed.png", tmp_path / "aimed.json"
    argv = ["xray", "--dof", "9", "--input", str(views), "--output", str(out), "--geometry", str(geometry)]
    assert main([*argv, "--patient", "example", "--no-progress"]) == 0
    # the centroids from the label map, read here with nibabel and the structures table
    _, mask_path, table_path = example_files()
    mask = nib.load(str(mask_path))
    labels = np.asarray(mask.dataobj)
    ids = pd.read_csv(table_path).set_index("structure")["id"]
    document = json.loads(geometry.read_text())
    centre = (configured().get("imaging.pixels") - 1) / 2.0
    for entry, name in zip(document["images"], ("vertebrae_T8", "heart")):
        voxels = np.argwhere(labels == int(ids[name]))
        centroid = nib.affines.apply_affine(mask.affine, voxels.mean(axis=0))
        pixel = np.array(entry["projection"]) @ np.append(centroid, 1.0)
        assert np.allclose(pixel[:2] / pixel[2], centre, atol=1.0), (name, pixel[:2] / pixel[2])


def test_a_view_aimed_at_a_point_puts_the_isocentre_there(tmp_path, coarse_example, cli_robots):
    from carmkin.imaging.patient import Patient
    from carmkin.imaging.settings import imaging
    from carmkin.imaging.volume import load_ct

    views = tmp_path / "views.csv"
    pd.DataFrame({"view": ["AP", "lateral"], "target": ["0 -20 10", "15;0;-30"]}).to_csv(views, index=False)
    out = tmp_path / "joints.csv"
    argv = ["ik", "--dof", "9", "--input", str(views), "--output", str(out), "--patient", str(coarse_example)]
    assert main([*argv, "--no-progress"]) == 0
    solved = pd.read_csv(out)
    assert (solved["status"] == "ok").all()
    robot = cli_robots[9]
    patient = Patient(load_ct(coarse_example, max_mib=100), imaging(configured()).placement)
    for (_, row), point in zip(solved.iterrows(), ([0.0, -20.0, 10.0], [15.0, 0.0, -30.0])):
        q = robot.to_si(row[list(robot.codes)].to_numpy(dtype=float)[None])[0]
        isocentre = robot.relative_placement(q).translation
        assert np.allclose(isocentre, patient.to_table(np.array([point]))[0], atol=1e-6)
        assert row["patient_clearance_mm"] > 0


@pytest.mark.parametrize(
    "rows, message",
    [
        ({"view": ["AP"], "target": ["liver"]}, "a target needs a patient"),
        ({"view": ["AP"], "target": ["kidney_middle"]}, "no structure 'kidney_middle'"),
        ({"view": ["AP"], "target": ["0 nan 0"]}, "not a finite point"),
        ({"view": ["oblique"], "target": ["liver"]}, "unknown view 'oblique'"),
    ],
)
def test_bad_targets_exit_2_naming_the_row(tmp_path, capsys, rows, message):
    views = tmp_path / "views.csv"
    pd.DataFrame(rows).to_csv(views, index=False)
    patient = "none" if message.startswith("a target needs") else "example"
    with pytest.raises(SystemExit) as stop:
        main(
            [
                "ik",
                "--dof",
                "9",
                "--input",
                str(views),
                "--output",
                str(tmp_path / "o.csv"),
                "--patient",
                patient,
            ]
        )
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "row 1" in err and "Traceback" not in err
    assert not (tmp_path / "o.csv").exists()


def test_a_view_is_refused_only_where_no_position_keeps_the_margin(tmp_path, cli_robots):
    """5 DoF, every named view without a position: a placed view has the view's angles and keeps the near
    margin; a refused one has no position among 3,000 uniform draws of CV and CH (drawn here) that keeps
    it."""
    params = configured()
    views = params.get("planning.views")
    margin_mm = params.get("planning.near_margin_mm")
    source = tmp_path / "views.csv"
    pd.DataFrame({"view": list(views)}).to_csv(source, index=False)
    out = tmp_path / "placed.csv"
    assert main(["ik", "--dof", "5", "--input", str(source), "--output", str(out), "--patient", "none"]) == 0
    placed = pd.read_csv(out)
    robot = cli_robots[5]
    checker = CollisionChecker(robot)
    rng = np.random.default_rng(11)
    refused = 0
    for (_, row), name in zip(placed.iterrows(), views):
        angles = [views[name].get(code, 0.0) for code in ("CW", "CT", "CO")]
        if row["status"] == "ok":
            assert np.allclose([row["CW"], row["CT"], row["CO"]], angles, atol=1e-6)
            assert row["table_clearance_mm"] >= margin_mm - 1e-3
            continue
        refused += 1
        assert row["status"] == "collides" and np.isnan(row["CV"])
        sample = np.zeros((3000, 5))
        sample[:, 0] = rng.uniform(0.0, 0.46, 3000)  # CV
        sample[:, 2] = rng.uniform(0.0, 0.15, 3000)  # CH
        sample[:, [1, 3, 4]] = np.deg2rad(angles)
        report = checker.check(sample)
        clear = np.where(report.collides, -np.inf, report.clearance_m * 1000.0)
        assert clear.max() < margin_mm, (
            f"{name}: a position {sample[np.argmax(clear)]} keeps {clear.max()} mm"
        )
    assert 0 < refused < len(views)
