"""The patient and the image, checked on phantoms written here: beads land where the geometry file's matrix
and a pinhole built from FK alone put them, a slab's line integral is its thickness times mu, a table move
shifts the image by the magnification, the CT's voxel order and format do not change the image, the body's
collision pieces agree with a dense point test on the mask, and bad CT files are refused before any work."""

from __future__ import annotations

import numpy as np
import pytest

from carmkin.errors import InputDataError
from carmkin.imaging.drr import DrrRenderer
from carmkin.imaging.geometry import view
from carmkin.imaging.patient import Patient, body_mask
from carmkin.imaging.settings import DetectorSettings, DrrSettings
from carmkin.imaging.volume import CtVolume, load_ct
from carmkin.kinematics.ik import AnalyticSolver
from carmkin.kinematics.robot import euler_deg
from carmkin.settings import ik_rule
from tests.conftest import configured, solver_settings
from tests.phantoms import as_lps_order, placement, slab_phantom, write_dicom_series, write_nifti

MU_WATER = 0.02059
#: An odd pixel count puts a pixel centre on the beam axis.
DETECTOR = DetectorSettings(source_x_m=0.5, detector_x_m=-0.425, detector_mm=200.0, pixels=95)
SIDDON = DrrSettings("siddon", voxel_mm=2.0, step_voxels=0.5, batch=4, mu_water_per_mm=MU_WATER)
TRILINEAR = DrrSettings("trilinear", voxel_mm=2.0, step_voxels=0.5, batch=4, mu_water_per_mm=MU_WATER)
BEADS = [(0.0, 0.0, 0.0), (30.0, -10.0, 20.0), (-26.0, 16.0, -30.0), (10.0, 20.0, 36.0)]
#: (CW, CT, CO) of the views the beads are imaged from: AP, an oblique one, lateral.
ANGLES = [(0.0, 0.0, 0.0), (5.0, 20.0, 30.0), (0.0, 0.0, -90.0)]


def aimed(robot, patient: Patient, target_ct_mm, angles) -> np.ndarray:
    """A 9-DoF configuration (SI) whose isocentre is the CT point, with R = Rx(CW) Ry(CT) Rz(CO), by the exact
    IK (collisions are not the point here)."""
    from scipy.spatial.transform import Rotation

    rotation = Rotation.from_euler("XYZ", angles, degrees=True).as_matrix()
    pose = np.concatenate([patient.to_table(np.array([target_ct_mm]))[0], euler_deg(rotation[None])[0]])
    solver = AnalyticSolver(robot, ik_rule(configured()), None, solver_settings())
    solved = solver.solve(pose[None])
    assert solved.status[0] != "unreachable", f"the test's view {angles} is out of reach"
    return solved.q[0]


def pinhole(robot, q, point_table_m) -> np.ndarray:
    """(column, row) of a table-frame point from FK alone: the line from the source through it meets the
    detector plane, whose axes are the end-effector's y and -z."""
    ee = robot.relative_placement(q).homogeneous
    source = ee[:3, :3] @ [DETECTOR.source_x_m, 0, 0] + ee[:3, 3]
    centre = ee[:3, :3] @ [DETECTOR.detector_x_m, 0, 0] + ee[:3, 3]
    normal = ee[:3, 0]
    t = (centre - source) @ normal / ((point_table_m - source) @ normal)
    hit = source + t * (point_table_m - source)
    pixel_m = DETECTOR.pixel_mm / 1000.0
    c0 = (DETECTOR.pixels - 1) / 2.0
    return np.array([c0 + (hit - centre) @ ee[:3, 1] / pixel_m, c0 - (hit - centre) @ ee[:3, 2] / pixel_m])


def centroid(image: np.ndarray, around: np.ndarray, half: int = 4) -> np.ndarray:
    """(column, row) centroid of the positive values of ``image`` in a window around a pixel."""
    c, r = np.rint(around).astype(int)
    window = np.clip(image[r - half : r + half + 1, c - half : c + half + 1], 0.0, None)
    rows, cols = np.mgrid[r - half : r + half + 1, c - half : c + half + 1]
    return np.array([(window * cols).sum(), (window * rows).sum()]) / window.sum()


@pytest.fixture(scope="module")
def bead_scene():
    """The bead phantom, the same slab without beads, both placed on the table top."""
    beads, empty = slab_phantom(beads=BEADS), slab_phantom()
    patient = Patient(CtVolume(beads.hu, beads.affine, "beads"), placement())
    patient_empty = Patient(CtVolume(empty.hu, empty.affine, "slab"), placement())
    return beads, patient, patient_empty


@pytest.mark.parametrize("angles", ANGLES)
def test_beads_land_where_the_matrix_and_a_pinhole_from_fk_put_them(robots, bead_scene, angles):
    phantom, patient, patient_empty = bead_scene
    robot = robots[9]
    q = aimed(robot, patient, phantom.beads[0], angles)
    v = view(robot, q, patient.ct_from_table, DETECTOR)
    image = DrrRenderer(patient.volume, SIDDON).render([v])[0]
    background = DrrRenderer(patient_empty.volume, SIDDON).render([v])[0]
    predicted = v.project(phantom.beads)
    for bead, pixel in zip(phantom.beads, predicted):
        independent = pinhole(robot, q, patient.to_table(bead[None])[0])
        assert np.allclose(pixel, independent, atol=1e-6), (bead, pixel, independent)
        found = centroid(image - background, pixel)
        assert np.linalg.norm(found - pixel) < 1.0, (angles, bead, found, pixel)
    assert np.allclose(predicted[0], (DETECTOR.pixels - 1) / 2.0, atol=1e-6)  # the isocentre bead: the centre


def test_a_uniform_slab_gives_the_line_integral_its_thickness_predicts(robots, bead_scene):
    _, _, patient = bead_scene  # water 60 mm thick from anterior to posterior
    robot = robots[9]
    q = aimed(robot, patient, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))  # AP: the beam along the slab's normal
    v = view(robot, q, patient.ct_from_table, DETECTOR)
    normal = np.array([0.0, 1.0, 0.0])  # the slab's faces are y = +-30 mm (anterior, posterior)
    pixels = [(47, 47), (40, 52), (55, 44), (47, 30)]
    for settings, tolerance in ((SIDDON, 0.002), (TRILINEAR, 0.01)):
        image = DrrRenderer(patient.volume, settings).render([v])[0]
        for column, row in pixels:
            target = (
                v.detector
                + (column - 47) * DETECTOR.pixel_mm * v.columns
                + (row - 47) * DETECTOR.pixel_mm * v.rows
            )
            direction = (target - v.source) / np.linalg.norm(target - v.source)
            expected = MU_WATER * 60.0 / abs(direction @ normal)
            assert image[row, column] == pytest.approx(expected, rel=tolerance), (
                settings.renderer,
                column,
                row,
            )


def test_a_table_move_shifts_a_bead_by_the_magnification_times_the_move(robots, bead_scene):
    phantom, patient, patient_empty = bead_scene
    robot = robots[9]
    q = aimed(robot, patient, phantom.beads[0], (0.0, 0.0, 0.0))
    moved = q.copy()
    tl = robot.codes.index("TL")
    moved[tl] += 0.02  # the table (and the patient) 20 mm towards +z of the end-effector
    renderer, empty = DrrRenderer(patient.volume, SIDDON), DrrRenderer(patient_empty.volume, SIDDON)
    bead = phantom.beads[1]
    found = []
    for qi in (q, moved):
        v = view(robot, qi, patient.ct_from_table, DETECTOR)
        image = renderer.render([v])[0] - empty.render([v])[0]
        found.append(centroid(image, v.project(bead[None])[0]))
    ee = robot.relative_placement(q).homogeneous
    source = ee[:3, :3] @ [DETECTOR.source_x_m, 0, 0] + ee[:3, 3]
    depth_mm = (
        (source - patient.to_table(bead[None])[0]) @ ee[:3, 0] * 1000.0
    )  # source to bead along the beam
    magnification = DETECTOR.sid_mm / depth_mm
    shift = found[1] - found[0]
    assert shift[1] == pytest.approx(-magnification * 20.0 / DETECTOR.pixel_mm, abs=0.3)
    assert abs(shift[0]) < 0.3


def test_the_ct_orientation_and_format_do_not_change_the_image(tmp_path, robots):
    """The bead phantom stored in RAS voxel order, in LPS voxel order (its affine says so) and as a DICOM
    series (LPS patient coordinates, slices shuffled): the same world, so the same image."""
    phantom = slab_phantom(beads=BEADS)
    lps_hu, lps_affine = as_lps_order(phantom)
    paths = {
        "ras": write_nifti(tmp_path / "ras.nii.gz", phantom.hu, phantom.affine),
        "lps": write_nifti(tmp_path / "lps.nii", lps_hu, lps_affine),
        "dicom": write_dicom_series(tmp_path / "dicom", phantom.hu, phantom.affine),
    }
    robot = robots[9]
    images = {}
    for name, path in paths.items():
        patient = Patient(load_ct(path, max_mib=100), placement())
        q = aimed(robot, patient, phantom.beads[1], (5.0, 20.0, 30.0))
        images[name] = DrrRenderer(patient.volume, TRILINEAR).render(
            [view(robot, q, patient.ct_from_table, DETECTOR)]
        )[0]
    assert images["ras"].max() > 1.0  # the slab is in the picture
    assert np.allclose(images["lps"], images["ras"], rtol=1e-4, atol=1e-5)
    assert np.allclose(images["dicom"], images["ras"], rtol=1e-4, atol=1e-5)


def _pieces_collide(obstacle, centres_m, radius_m) -> np.ndarray:
    import coal

    hits = np.zeros(len(centres_m), dtype=bool)
    sphere = coal.Sphere(radius_m)
    for i, centre in enumerate(centres_m):
        placement_ = coal.Transform3s(np.eye(3), centre)
        for shape in obstacle.shapes:
            result = coal.CollisionResult()
            if coal.collide(sphere, placement_, shape, coal.Transform3s(), coal.CollisionRequest(), result):
                hits[i] = True
                break
    return hits


def _signed_distance(patient: Patient, mask: np.ndarray, centres_m: np.ndarray) -> np.ndarray:
    """Signed distance (m; negative inside) from each centre to the body of a voxel mask, densely: the
    Euclidean distance transforms of the mask and of its complement at the centre's voxel, or, off the grid,
    the distance to the nearest body voxel centre."""
    from scipy import ndimage
    from scipy.spatial import cKDTree

    spacing = patient.volume.spacing_mm
    outside = ndimage.distance_transform_edt(~mask, sampling=spacing)
    inside = ndimage.distance_transform_edt(mask, sampling=spacing)
    index = np.rint(patient.volume.to_index(patient.to_ct(centres_m))).astype(int)
    on_grid = np.all((index >= 0) & (index < np.array(mask.shape)), axis=1)
    points = patient.to_table(patient.volume.to_world(np.argwhere(mask)))
    distance = cKDTree(points).query(centres_m)[0] * 1000.0
    i = tuple(index[on_grid].T)
    distance[on_grid] = outside[i] - inside[i]
    return distance / 1000.0


@pytest.mark.parametrize("source", ["slab", "example"])
def test_the_body_pieces_agree_with_a_dense_point_test_on_the_mask(source, coarse_example):
    """Spheres (8 mm) around the body: those the mask's voxel centres put clearly inside (beyond a band of the
    outline's grid plus a voxel) must touch a piece; on the convex slab, those clearly outside must not. (The
    example's hulls also cover its concavities: conservative, counted but not failed.)"""
    if source == "slab":
        phantom = slab_phantom()
        patient = Patient(CtVolume(phantom.hu, phantom.affine, "slab"), placement())
    else:
        patient = Patient(load_ct(coarse_example, max_mib=100), placement(surface_mm=6.0, slabs=6))
    rng = np.random.default_rng(7)
    vertices = patient.outline.vertices
    centres = rng.uniform(vertices.min(axis=0) - 0.03, vertices.max(axis=0) + 0.03, size=(1500, 3))
    radius = 0.008
    hits = _pieces_collide(patient.obstacle, centres, radius)
    distance = _signed_distance(patient, body_mask(patient.volume, patient.placement.body_hu), centres)
    band = (patient.placement.surface_mm + float(patient.volume.spacing_mm.max())) / 1000.0
    inside, outside = distance < radius - band, distance > radius + band
    assert inside.sum() > 50 and outside.sum() > 50
    assert hits[inside].all(), f"{(~hits[inside]).sum()} spheres in the body miss every piece"
    if source == "slab":
        assert not hits[outside].any(), f"{hits[outside].sum()} spheres clear of the slab touch a piece"


def test_bad_ct_files_are_refused_before_any_voxel_is_read(tmp_path):
    phantom = slab_phantom()
    (tmp_path / "text.nii.gz").write_text("not a volume\n")
    (tmp_path / "notes.txt").write_text("hello\n")
    (tmp_path / "empty").mkdir()
    write_nifti(tmp_path / "unoriented.nii", phantom.hu, phantom.affine, codes=0)
    write_nifti(tmp_path / "flat.nii", phantom.hu[:, :, :1], phantom.affine)
    write_nifti(tmp_path / "fine.nii", phantom.hu, phantom.affine)
    cases = {
        "text.nii.gz": "not a readable NIfTI",
        "notes.txt": "not a volume: expected a NIfTI file",
        "empty": "a folder without DICOM files",
        "absent.nii": "no such file or folder",
        "unoriented.nii": "states no orientation",
        "flat.nii": "not a 3D volume",
    }
    for name, message in cases.items():
        with pytest.raises(InputDataError, match=message):
            load_ct(tmp_path / name, max_mib=100)
    with pytest.raises(InputDataError, match=r"60 x 40 x 60 voxels, 1 MiB as float32; the limit is"):
        load_ct(tmp_path / "fine.nii", max_mib=0.5)


def test_the_xray_benchmark_runs_on_tiny_inputs(capsys):
    """``python -m carmkin.bench.xray`` end to end on one view of 24 pixels and 20 configurations: its
    trilinear DRR agrees with Siddon's on the same 4 mm volume, and both tables are printed."""
    import json

    from carmkin.bench.xray import main

    main(["--voxels", "4", "--pixels", "24", "--views", "1", "--repeats", "1", "--configurations", "20"])
    out = capsys.readouterr().out
    rows = [json.loads(line) for line in out.splitlines() if line.startswith("{")]
    drr, collisions = rows[0], rows[1]
    assert drr["pixels"] == 24 and drr["voxel_mm"] == "4" and drr["trilinear_s"] > 0
    assert drr["ncc_siddon_same_min"] > 0.99  # the same volume, sampled every voxel
    assert collisions["collides_patient_p50_us"] > 0 and collisions["check_table_p99_us"] > 0
    assert "| pixels | CT spacing (mm) |" in out and "| query | table only p50 / p99 (us) |" in out
