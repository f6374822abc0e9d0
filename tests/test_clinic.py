"""The clinical verbs with a patient on the table top (a coarse copy of the example chest CT made at test
time): `carmkin xray` writes its images and geometry, `ik` and `plan` report the patient's clearance apart
from the table's and keep the C-arm off the body, `show` draws the body and the X-ray cone; bad CT files exit
2 before any work."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from carmkin.cli.main import main
from carmkin.imaging.patient import Patient
from carmkin.imaging.volume import CtVolume, load_ct
from carmkin.kinematics.collision import CollisionChecker
from tests.conftest import configured
from tests.phantoms import placement, slab_phantom

#: 9-DoF configurations near the chest: AP, lateral (CO -90) and an oblique view, the table raised.
JOINTS = pd.DataFrame(
    {
        "CL": [0.0, 0.0, -0.05],
        "CV": [0.0, 0.0, 0.02],
        "CW": [0.0, 0.0, 5.0],
        "CH": [0.075, 0.075, 0.05],
        "CT": [0.0, 0.0, 15.0],
        "CO": [0.0, -90.0, 30.0],
        "TV": [0.2, 0.2, 0.18],
        "TL": [0.0, 0.0, 0.02],
        "TT": [0.0, 0.0, 0.01],
    }
)


@pytest.fixture(scope="module")
def chest(coarse_example):
    """The coarse chest placed as conf/ places the example (imaging.patient)."""
    from carmkin.imaging.settings import imaging

    return Patient(load_ct(coarse_example, max_mib=100), imaging(configured()).placement)


def test_xray_renders_each_row_and_writes_its_geometry(tmp_path, coarse_example, chest, cli_robots, capsys):
    source = tmp_path / "joints.csv"
    JOINTS.to_csv(source, index=False)
    out, geometry = tmp_path / "drr.png", tmp_path / "drr.json"
    argv = ["xray", "--dof", "9", "--input", str(source), "--output", str(out), "--geometry", str(geometry)]
    assert main([*argv, "--patient", str(coarse_example), "--rows", "1,3", "--no-progress"]) == 0
    assert sorted(p.name for p in tmp_path.glob("drr*")) == ["drr.json", "drr_0001.png", "drr_0003.png"]
    document = json.loads(geometry.read_text())
    robot = cli_robots[9]
    settings = configured()
    detector = settings.get("imaging.pixels"), settings.get("imaging.detector_mm")
    for entry, row in zip(document["images"], (1, 3)):
        q = robot.to_si(JOINTS.iloc[[row - 1]].to_numpy())[0]
        ee = robot.relative_placement(q).homogeneous
        assert entry["row"] == row and entry["file"] == f"drr_{row:04d}.png"
        assert entry["sid_mm"] == pytest.approx(925.0) and entry["pixels"] == [detector[0]] * 2
        assert entry["pixel_spacing_mm"] == pytest.approx([detector[1] / detector[0]] * 2)
        source_m = ee[:3, :3] @ [0.5, 0.0, 0.0] + ee[:3, 3]  # the URDF's source: +x of the end-effector
        assert np.allclose(entry["source_table_m"], source_m, atol=1e-9)
        projection = np.array(entry["projection"])
        iso = np.append(chest.to_ct(ee[None, :3, 3])[0], 1.0)
        pixel = projection @ iso
        assert np.allclose(pixel[:2] / pixel[2], (detector[0] - 1) / 2.0, atol=1e-6)  # the centre pixel
        report = CollisionChecker(robot, chest.obstacle).check(q[None])
        assert entry["patient_clearance_mm"] == pytest.approx(report.patient_clearance_m[0] * 1000.0)
    assert "mm from the patient" in capsys.readouterr().out


def test_xray_refuses_bad_ct_files_and_writes_nothing(tmp_path, capsys):
    source = tmp_path / "joints.csv"
    JOINTS.to_csv(source, index=False)
    (tmp_path / "scan.nii.gz").write_text("not a volume")
    for patient, message in (("scan.nii.gz", "not a readable NIfTI"), ("none", "needs a patient")):
        with pytest.raises(SystemExit) as stop:
            main(
                ["xray", "--dof", "9", "--input", str(source), "--output", str(tmp_path / "x.png")]
                + ["--patient", str(tmp_path / patient) if patient != "none" else "none", "--no-progress"]
            )
        assert stop.value.code == 2
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err
    assert not list(tmp_path.glob("x*"))


def test_ik_keeps_the_c_arm_off_the_patient_and_reports_both_clearances(tmp_path, coarse_example, cli_robots):
    """The chest placed 80 mm off the table's centre line (imaging.patient.lateral_m) and a lateral view (CO
    -90)
    with the isocentre 200 mm to the other side: the detector, 425 mm from the isocentre, is 35 mm inside the
    body. Every solution of a pose has the same place relative to the table top, so the pose touches the
    patient
    (collides) where the table alone lets it be ok; an AP view at the chest's centre is ok with both."""
    from carmkin.config import dump

    params = tmp_path / "params.yaml"
    params.write_text(dump(configured("imaging.patient.lateral_m=0.08").raw))
    robot = cli_robots[9]
    poses = pd.DataFrame(
        [[0.132, -0.2, 0.35, 0.0, 0.0, -90.0], [0.11, 0.08, 0.35, 0.0, 0.0, 0.0]],
        columns=["tx", "ty", "tz", "rx", "ry", "rz"],
    )
    poses.to_csv(tmp_path / "poses.csv", index=False)
    results = {}
    for patient in ("none", str(coarse_example)):
        out = tmp_path / f"ik_{len(results)}.csv"
        argv = ["ik", "--dof", "9", "--input", str(tmp_path / "poses.csv"), "--output", str(out)]
        assert main([*argv, "--patient", patient, "--params", str(params), "--no-progress"]) == 0
        results[patient] = pd.read_csv(out)
    alone, with_patient = results["none"], results[str(coarse_example)]
    assert alone["status"].tolist() == ["ok", "ok"] and alone["patient_clearance_mm"].isna().all()
    assert with_patient["status"].tolist() == ["collides", "ok"]
    assert np.isnan(with_patient["patient_clearance_mm"].iloc[0])  # in contact
    from carmkin.imaging.settings import imaging

    placed = Patient(
        load_ct(coarse_example, max_mib=100),
        imaging(configured("imaging.patient.lateral_m=0.08")).placement,
    )
    q = robot.to_si(with_patient[list(robot.codes)].iloc[[1]].to_numpy())
    report = CollisionChecker(robot, placed.obstacle).check(q)
    free = with_patient.iloc[1]
    assert free["patient_clearance_mm"] == pytest.approx(report.patient_clearance_m[0] * 1000.0, abs=1e-6)
    assert free["table_clearance_mm"] == pytest.approx(report.clearance_m[0] * 1000.0, abs=1e-6)


def test_plan_and_show_carry_the_patient(tmp_path, coarse_example, chest):
    source = tmp_path / "joints.csv"
    JOINTS.iloc[:2].to_csv(source, index=False)
    trajectory = tmp_path / "trajectory.csv"
    argv = ["plan", "--dof", "9", "--input", str(source), "--output", str(trajectory), "--no-progress"]
    assert main([*argv, "--patient", str(coarse_example)]) == 0
    rows = pd.read_csv(trajectory)
    assert (rows["patient_clearance_mm"] > 0).all() and (rows["clearance_mm"] > 0).all()
    sizes = {}
    for patient in ("none", str(coarse_example)):
        page, picture = tmp_path / f"scene_{len(sizes)}.html", tmp_path / f"scene_{len(sizes)}.png"
        argv = ["show", "--dof", "9", "--input", str(source), "--output", str(page), "--png", str(picture)]
        assert main([*argv, "--patient", patient, "--rows", "1"]) == 0
        sizes[patient] = page.stat().st_size
    # the page embeds the body's outline: its vertices (float32) and faces (uint32), base64 in the page
    outline = chest.outline
    assert sizes[str(coarse_example)] - sizes["none"] > 0.9 * (outline.vertices.size + outline.faces.size) * 4


def test_the_phantom_placement_lies_on_the_table_top():
    phantom = slab_phantom()
    patient = Patient(CtVolume(phantom.hu, phantom.affine, "slab"), placement(lift_m=0.01, lateral_m=0.02))
    vertices = patient.outline.vertices
    assert vertices[:, 0].min() == pytest.approx(0.01)  # the lowest point 10 mm above the top
    assert (vertices[:, 1].min() + vertices[:, 1].max()) / 2 == pytest.approx(0.02)
    # supine, head +z: the slab's anterior face (world +y, 30 mm) is up, its superior face (+z, 50 mm)
    # towards +z
    top = patient.to_table(np.array([[0.0, 30.0, 0.0]]))[0]
    head = patient.to_table(np.array([[0.0, 0.0, 50.0]]))[0]
    centre = patient.to_table(np.zeros((1, 3)))[0]
    assert top[0] - centre[0] == pytest.approx(0.03) and head[2] - centre[2] == pytest.approx(0.05)
    left = patient.to_table(np.array([[-50.0, 0.0, 0.0]]))[0]  # RAS: -x is the patient's left
    assert left[1] - centre[1] == pytest.approx(0.05)  # supine, head +z: R = A x S = -y, so left is +y


@pytest.mark.parametrize("verb", ["fk", "ik", "show", "plan", "xray"])
def test_a_file_that_is_not_utf8_exits_2_naming_its_line(tmp_path, capsys, verb):
    """A byte that is not UTF-8 on the second data row (a Latin-1 'e' with an accent): exit 2, the file and
    its line named, no traceback, nothing written."""
    source = tmp_path / "rows.csv"
    source.write_bytes(b"CV,CW,CH,CT,CO\n0.1,0,0.05,0,0\n0.1,0,0.05,0,0 \xe9\n")
    out = tmp_path / ("out.html" if verb == "show" else "out.png" if verb == "xray" else "out.csv")
    with pytest.raises(SystemExit) as stop:
        main([verb, "--dof", "5", "--input", str(source), "--output", str(out)])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert f"{source}: line 3: byte 0xe9 is not UTF-8" in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rows.csv"]


def test_xray_refuses_an_output_that_is_a_folder(tmp_path, capsys):
    source = tmp_path / "joints.csv"
    JOINTS.to_csv(source, index=False)
    (tmp_path / "drr.png").mkdir()
    with pytest.raises(SystemExit) as stop:
        main(["xray", "--dof", "9", "--input", str(source), "--output", str(tmp_path / "drr.png")])
    assert stop.value.code == 2 and "not a folder" in capsys.readouterr().err
    assert list((tmp_path / "drr.png").iterdir()) == []


def test_a_utf8_file_with_a_bom_and_crlf_line_ends_still_reads(tmp_path):
    source = tmp_path / "rows.csv"
    source.write_bytes(b"\xef\xbb\xbfCV,CW,CH,CT,CO\r\n0.1,0,0.05,0,0\r\n0.2,0,0.05,0,30\r\n")
    assert main(["fk", "--dof", "5", "--input", str(source), "--output", str(tmp_path / "p.csv")]) == 0
    assert list(pd.read_csv(tmp_path / "p.csv")["CO"]) == [0, 30]
