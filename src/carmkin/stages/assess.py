"""Stage ``assess``: every learned model judged by the image it would give (the paper's "clinical
assessment through simulated X-ray generation"), per DoF.

- **IK.** Each test pose is taken as the image a clinician asked for. Each IK family's predicted joints
  (clipped to the limits) and the exact IK's solution give the image the C-arm would take instead. The two
  are compared by the reprojection of landmarks through the two projection matrices (:func:`landmark_errors`):
  the pose's isocentre and the 8 corners of an ``assess.cube_mm`` cube around it (table-top axes), the
  anatomy a view at that pose centres. Errors are in mm at the detector and back-projected to the isocentre
  plane (divided by the magnification at the isocentre); per test row its worst landmark.
- **FK.** Each FK family's predicted pose taken as the imaging geometry (the paper's "pose prior" for 2D/3D
  registration), against the true pose of the test configuration: the same landmarks.
- **DRR.** ``assess.drr_views`` views aimed at structures of DiffDRR's example chest CT (its patient placed
  by ``imaging.patient``): the DRR of the requested pose against the DRR of each IK family's answer, by
  normalised cross-correlation (NCC), and a figure of the requested image, the best and the worst family's
  and their differences.

Outputs: ``reports/assess/dof<N>.csv`` (direction, family, metric, value), ``reports/assess/drr_dof<N>.csv``
(view, target, family, NCC), ``reports/metrics/assess/dof<N>.json``, ``reports/figures/assess_dof<N>.png``,
all logged to MLflow. Landmark projection renders nothing; the DRR sample is the stage's only rendering.
"""

from __future__ import annotations

from dataclasses import dataclass

import mlflow
import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation

from carmkin import settings
from carmkin.choices import POSE_COMPONENTS
from carmkin.data.samples import learning_data, learning_frames
from carmkin.errors import ConfigError
from carmkin.files import write_atomic, write_csv, write_json
from carmkin.imaging.drr import DrrRenderer, ncc
from carmkin.imaging.geometry import placements, project_points, view_of
from carmkin.imaging.patient import Patient
from carmkin.imaging.settings import DetectorSettings, ImagingSettings, imaging
from carmkin.imaging.volume import load_ct
from carmkin.kinematics.ik import AnalyticSolver
from carmkin.kinematics.robot import CarmTable, euler_deg, rotation_matrices
from carmkin.learning import settings as learning
from carmkin.learning.models import load_model, trained_families
from carmkin.paths import PATHS
from carmkin.planning.settings import views as named_views
from carmkin.reporting.radiograph import comparison_png
from carmkin.tracking.runs import log_numbers, stage_run

#: The exact IK's answers are the family of this name in the tables.
EXACT = "exact_ik"
#: Shares of test rows whose worst landmark is within these (mm at the isocentre).
WITHIN_MM = (1.0, 5.0)


@dataclass(frozen=True)
class AssessStage:
    tracking: settings.TrackingSettings
    assess: settings.AssessSettings
    directions: tuple[str, ...]
    imaging: ImagingSettings
    views: dict
    rule: settings.IkRule
    solver: settings.SolverSettings
    convention: str
    threads: int  # evaluate.threads: the models predict the test rows with them (the same answers)


def configure(params: settings.Params, dof: int) -> AssessStage:
    assessment = settings.assess(params)
    views = named_views(params)
    unknown = [v for v in assessment.views if v not in views]
    if unknown:
        raise ConfigError("assess.views", list(assessment.views), f"names of planning.views {list(views)}")
    return AssessStage(
        settings.tracking(params),
        assessment,
        learning.directions(params),
        imaging(params),
        {name: dict(views[name]) for name in assessment.views},
        settings.ik_rule(params),
        settings.solver(params),
        settings.pose_convention(params),
        params.integer("evaluate.threads"),
    )


def landmarks(isocentres: np.ndarray, cube_mm: float) -> np.ndarray:
    """(N, 9, 3) table-top points (m): each isocentre, then the corners of a cube of ``cube_mm`` around it."""
    half = cube_mm / 2000.0
    corners = np.array([[a, b, c] for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)]) * half
    return isocentres[:, None] + np.vstack([np.zeros((1, 3)), corners])[None]


def landmark_errors(
    true_ee: np.ndarray, predicted_ee: np.ndarray, points: np.ndarray, detector: DetectorSettings
) -> tuple[np.ndarray, np.ndarray]:
    """(N, K) distance (mm) between each landmark's pixel in the true image and in the predicted one, at the
    detector and back-projected to the isocentre plane; inf where a landmark is behind a source."""
    shift = np.linalg.norm(
        project_points(true_ee, points, detector) - project_points(predicted_ee, points, detector), axis=-1
    )
    at_detector = np.where(np.isfinite(shift), shift * detector.pixel_mm, np.inf)
    magnification = detector.sid_mm / (detector.source_x_m * 1000.0)
    return at_detector, at_detector / magnification


def summarise(at_detector: np.ndarray, at_isocentre: np.ndarray) -> dict[str, float]:
    """Per test row its worst landmark: medians, p95, the shares within WITHIN_MM at the isocentre, and the
    isocentre landmark's own median."""
    worst_iso, worst_detector = at_isocentre.max(axis=1), at_detector.max(axis=1)
    out = {
        "isocentre_mm_median": float(np.median(worst_iso)),
        "isocentre_mm_p95": float(np.percentile(worst_iso, 95)),
        "detector_mm_median": float(np.median(worst_detector)),
        "centre_mm_median": float(np.median(at_isocentre[:, 0])),
    }
    for limit in WITHIN_MM:
        out[f"within_{limit:g}mm"] = float(np.mean(worst_iso <= limit))
    return out


def pose_placements(poses: pd.DataFrame, convention: str) -> np.ndarray:
    """(N, 4, 4) placements of pose rows (tx ty tz in m, rx ry rz in deg in ``convention``)."""
    return placements(poses[["tx", "ty", "tz"]].to_numpy(dtype=float), rotation_matrices(poses, convention))


def configuration_placements(robot: CarmTable, q: np.ndarray) -> np.ndarray:
    """(N, 4, 4) end-effector placements (table-top frame) of configurations (SI)."""
    pose = robot.fk(q)
    return placements(pose.translation, pose.rotation)


class IkAnswers:
    """The configurations each IK family (its model loaded once, its prediction clipped to the limits) and the
    exact IK give for poses."""

    def __init__(self, stage: AssessStage, dof: int, robot: CarmTable):
        self.robot, self.threads = robot, stage.threads
        families = trained_families(PATHS.training_summary(dof)) if "ik" in stage.directions else ()
        self.models = {f: load_model(PATHS.model(dof, "ik", f)) for f in families}
        self.exact = AnalyticSolver(robot, stage.rule, None, stage.solver)

    def __call__(self, poses: pd.DataFrame) -> dict[str, np.ndarray]:
        """Family (and EXACT) -> (N, nq) SI configurations for the pose rows (NaN rows: the exact IK found
        none)."""
        robot, answers = self.robot, {}
        for family, model in self.models.items():
            predicted = model.predict(poses, threads=self.threads)[list(robot.codes)].to_numpy(dtype=float)
            answers[family] = np.clip(robot.to_si(predicted), robot.lower, robot.upper)
        answers[EXACT] = self.exact.solve(poses[list(POSE_COMPONENTS)].to_numpy(dtype=float)).q
        return answers


def image_rows(stage: AssessStage, dof: int, robot: CarmTable, answers: IkAnswers) -> list[dict]:
    """The landmark metrics of every IK family, the exact IK and every FK family on the test split."""
    samples, index = learning_data(PATHS, dof)
    detector = stage.imaging.detector
    rows = []
    poses, _ = learning_frames(samples, index, "ik", "test")
    true_ee = pose_placements(poses, stage.convention)
    points = landmarks(true_ee[:, :3, 3], stage.assess.cube_mm)
    for family, q in answers(poses).items():
        solved = np.all(np.isfinite(q), axis=1)
        predicted = configuration_placements(robot, np.where(solved[:, None], q, 0.0))
        at_detector, at_iso = landmark_errors(true_ee, predicted, points, detector)
        at_detector[~solved], at_iso[~solved] = np.inf, np.inf
        numbers = {**summarise(at_detector, at_iso), "answered": float(solved.mean())}
        rows += [{"direction": "ik", "family": family, "metric": k, "value": v} for k, v in numbers.items()]
    if "fk" in stage.directions:
        joints, true_poses = learning_frames(samples, index, "fk", "test")
        true_ee = pose_placements(true_poses, stage.convention)
        points = landmarks(true_ee[:, :3, 3], stage.assess.cube_mm)
        for family in trained_families(PATHS.training_summary(dof)):
            model = load_model(PATHS.model(dof, "fk", family))
            predicted = pose_placements(
                model.predict(joints, threads=stage.threads), model.task.robot.pose_convention
            )
            numbers = summarise(*landmark_errors(true_ee, predicted, points, detector))
            rows += [
                {"direction": "fk", "family": family, "metric": k, "value": v} for k, v in numbers.items()
            ]
    return rows


def aimed_placements(stage: AssessStage, patient: Patient) -> list[tuple[str, str, np.ndarray]]:
    """The DRR sample: (view, target, (4, 4) placement in the table-top frame) of ``assess.drr_views`` pairs
    of
    views x targets drawn with ``assess.seed``: the view's rotation Rx(CW) Ry(CT) Rz(CO), the isocentre at the
    target's centroid."""
    pairs = [(v, t) for v in stage.assess.views for t in stage.assess.targets]
    rng = np.random.default_rng(stage.assess.seed)
    picked = rng.choice(len(pairs), size=min(stage.assess.drr_views, len(pairs)), replace=False)
    out = []
    for k in sorted(int(i) for i in picked):
        view, target = pairs[k]
        angles = [stage.views[view].get(code, 0.0) for code in ("CW", "CT", "CO")]
        placement = np.eye(4)
        placement[:3, :3] = Rotation.from_euler("XYZ", angles, degrees=True).as_matrix()
        placement[:3, 3] = patient.to_table(patient.structure_centroid(target)[None])[0]
        out.append((view, target, placement))
    return out


def drr_sample(
    stage: AssessStage, robot: CarmTable, answers: IkAnswers
) -> tuple[pd.DataFrame, dict[str, np.ndarray]]:
    """NCC of each IK family's DRR against the requested view's, per aimed view; the first view's images by
    name (``requested`` and each family that answered), for the figure."""
    patient = Patient(load_ct("example", stage.imaging.max_ct_mib), stage.imaging.placement)
    detector = stage.imaging.detector.with_pixels(stage.assess.drr_pixels)
    renderer = DrrRenderer(patient.body_volume, stage.imaging.drr)
    aimed = aimed_placements(stage, patient)
    rows, first = [], {}
    for k, (view, target, placement) in enumerate(aimed):
        pose = np.concatenate([placement[:3, 3], euler_deg(placement[None, :3, :3], stage.convention)[0]])
        frame = pd.DataFrame([pose], columns=list(POSE_COMPONENTS))
        answered_q = answers(frame)
        names = [name for name, q in answered_q.items() if np.all(np.isfinite(q))]
        views = [view_of(placement, patient.ct_from_table, detector)]
        answered = [configuration_placements(robot, answered_q[n])[0] for n in names]
        views += [view_of(ee, patient.ct_from_table, detector) for ee in answered]
        images = renderer.render(views)
        for name, image in zip(names, images[1:]):
            rows.append({"view": view, "target": target, "family": name, "ncc": ncc(images[0], image)})
        if EXACT not in names:  # the requested pose is out of this DoF's reach
            rows.append({"view": view, "target": target, "family": EXACT, "ncc": np.nan})
        if k == 0:
            first = {"requested": images[0], **dict(zip(names, images[1:]))}
    return pd.DataFrame(rows, columns=["view", "target", "family", "ncc"]), first


def run(stage: AssessStage, dof: int) -> pd.DataFrame:
    robot = CarmTable(dof, pose_convention=stage.convention)
    with stage_run(stage.tracking, "assess", dof):
        answers = IkAnswers(stage, dof, robot)
        table = pd.DataFrame(image_rows(stage, dof, robot, answers))
        drr, first = drr_sample(stage, robot, answers)
        learned = drr[drr["family"] != EXACT].dropna()
        for family, group in learned.groupby("family", sort=False):
            ncc_row = {"direction": "ik", "family": family, "metric": "drr_ncc_median"}
            table.loc[len(table)] = {**ncc_row, "value": float(group["ncc"].median())}
        write_csv(PATHS.table("assess", dof), table)
        write_csv(PATHS.assess_drr(dof), drr)
        summary = {
            direction: {
                family: dict(zip(group["metric"], group["value"].astype(float)))
                for family, group in part.groupby("family", sort=False)
            }
            for direction, part in table.groupby("direction", sort=False)
        }
        write_json(PATHS.metrics("assess", dof), {"dof": dof, **summary})
        figure = PATHS.figure("assess", dof)
        view, target = (drr["view"].iloc[0], drr["target"].iloc[0]) if len(drr) else (None, None)
        shown = learned[(learned["view"] == view) & (learned["target"] == target)]
        scores = dict(zip(shown["family"], shown["ncc"]))  # the first view's, for its figure
        if scores:
            best, worst = max(scores, key=scores.get), min(scores, key=scores.get)
            title = f"{dof}-DoF, {view} aimed at {target}"
            images = {best: first[best], worst: first[worst]}
            write_atomic(figure, lambda tmp: comparison_png(first["requested"], images, scores, title, tmp))
            mlflow.log_artifact(str(figure))
        log_numbers(summary)
        mlflow.log_artifact(str(PATHS.table("assess", dof)))
    return table
