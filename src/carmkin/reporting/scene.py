"""Pictures of configurations: the robot's collision shapes, colliding ones highlighted.

- :func:`scene_html`: a self-contained interactive 3D page (Pinocchio's ``MeshcatVisualizer``; the
  page embeds meshcat's viewer and the scene, so it opens offline). Each configuration is its own
  group (``/carmkin/row_<i>``, toggled in the viewer's control panel); with several rows the shapes
  are translucent, so a path reads as a ghosted sequence.
- :func:`scene_png`: a static rendering of the same shapes with matplotlib (boxes, cylinders and
  ellipsoids as polygons), one view from the front right, above.

Colours: C-arm shapes blue-grey, table shapes sand, shapes in a colliding C-arm/table pair red. With a
:class:`Patient`: its body outline (skin, translucent; red where the C-arm touches it) on the table top and
the
X-ray cone from the source to the detector's corners (yellow).
"""

from __future__ import annotations

import contextlib
import io
import subprocess
from collections.abc import Sequence
from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from carmkin.imaging.patient import Patient
from carmkin.imaging.settings import DetectorSettings
from carmkin.kinematics.collision import CollisionChecker
from carmkin.kinematics.robot import CarmTable

CARM_RGBA = (0.42, 0.52, 0.66, 1.0)
TABLE_RGBA = (0.83, 0.74, 0.55, 1.0)
CONTACT_RGBA = (0.86, 0.12, 0.12, 1.0)
#: The initial view of the page (world frame, m): from the front right, above, towards the table.
CAMERA_TARGET = np.array([0.0, 0.8, 0.8])
CAMERA_POSITION = np.array([2.1, -2.3, 2.0])


SKIN_RGBA = (0.93, 0.72, 0.6, 0.85)
CONE_RGBA = (1.0, 0.85, 0.1, 1.0)


@dataclass
class Clinic:
    """What a clinical scene adds to the robot: the patient on the table top and the X-ray detector."""

    patient: Patient
    detector: DetectorSettings

    def checker(self, robot: CarmTable) -> CollisionChecker:
        return CollisionChecker(robot, self.patient.obstacle)

    def cone(self) -> np.ndarray:
        """(8, 2, 3) segments of the X-ray cone in the end-effector frame (m): source to each detector corner,
        and the detector's edges."""
        s, d, h = self.detector.source_x_m, self.detector.detector_x_m, self.detector.detector_mm / 2000.0
        corners = [np.array([d, a * h, b * h]) for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
        source = np.array([s, 0.0, 0.0])
        return np.array(
            [(source, c) for c in corners] + [(corners[k], corners[(k + 1) % 4]) for k in range(4)]
        )


def contact_shapes(robot: CarmTable, q: np.ndarray, clinic: Clinic | None = None) -> list[set[int]]:
    """For (N, nq) configurations (SI): the geometry indices in a colliding C-arm/table (or C-arm/patient)
    pair,
    per row; the patient's pieces are the indices beyond the robot's own shapes."""
    checker = CollisionChecker(robot) if clinic is None else clinic.checker(robot)
    return [checker.touching_shapes(qi) for qi in np.atleast_2d(q)]


def frames_in_world(robot: CarmTable, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(4, 4) world placements of the table top and of the C-arm end-effector at q (SI)."""
    pin.forwardKinematics(robot.model, robot.data, q)
    pin.updateFramePlacements(robot.model, robot.data)
    return robot.data.oMf[robot.table_frame].homogeneous, robot.data.oMf[robot.ee_frame].homogeneous


def _clinic_objects(
    viewer, node: str, robot: CarmTable, q: np.ndarray, clinic: Clinic, touched: bool
) -> None:
    """The patient's outline and the cone under ``node``, placed at q (SI)."""
    import meshcat.geometry as mg

    table, ee = frames_in_world(robot, q)
    outline = clinic.patient.outline
    colour = CONTACT_RGBA if touched else SKIN_RGBA
    skin = mg.MeshLambertMaterial(color=_hex(colour), opacity=SKIN_RGBA[3], transparent=True)
    viewer[f"{node}/patient"].set_object(mg.TriangularMeshGeometry(outline.vertices, outline.faces), skin)
    viewer[f"{node}/patient"].set_transform(table)
    points = clinic.cone().reshape(-1, 3).T
    viewer[f"{node}/cone"].set_object(
        mg.LineSegments(mg.PointsGeometry(points), mg.LineBasicMaterial(color=_hex(CONE_RGBA), linewidth=2))
    )
    viewer[f"{node}/cone"].set_transform(ee)


def _colour(robot: CarmTable, index: int, touching: set[int], alpha: float) -> np.ndarray:
    name = robot.collision_model.geometryObjects[index].name
    rgba = CONTACT_RGBA if index in touching else CARM_RGBA if name.startswith("CArm") else TABLE_RGBA
    return np.array([*rgba[:3], alpha])


def scene_html(robot: CarmTable, q: np.ndarray, clinic: Clinic | None = None) -> str:
    """The interactive page of (N, nq) configurations (SI), as one self-contained HTML string (with the
    patient
    and the X-ray cone of each configuration where ``clinic`` is given)."""
    import meshcat
    from pinocchio.visualize import MeshcatVisualizer

    q = np.atleast_2d(q)
    with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its server's URL
        viewer = meshcat.Visualizer()  # a local server for the duration of the build
    try:
        alpha = 1.0 if len(q) == 1 else 0.45
        own = len(robot.collision_model.geometryObjects)
        for row, (qi, touching) in enumerate(zip(q, contact_shapes(robot, q, clinic))):
            geometry = robot.collision_model.copy()
            for index, obj in enumerate(geometry.geometryObjects):
                obj.meshColor = _colour(robot, index, touching, alpha if not touching else 1.0)
            visualizer = MeshcatVisualizer(robot.model, geometry, geometry)
            visualizer.initViewer(viewer=viewer)
            visualizer.loadViewerModel(rootNodeName=f"carmkin/row_{row}")
            visualizer.display(qi)
            if clinic is not None:
                touched = any(i >= own for i in touching)
                _clinic_objects(viewer, f"carmkin/row_{row}", robot, qi, clinic, touched)
        _camera(viewer)
        return viewer.static_html()
    finally:
        _stop(viewer)


#: Frames an animated page holds at most (the trajectory is resampled evenly in time to fit).
MAX_FRAMES = 600
MARKER_RGBA = (0.95, 0.55, 0.1, 1.0)


def trajectory_html(robot: CarmTable, t: np.ndarray, q: np.ndarray, clinic: Clinic | None = None) -> str:
    """A self-contained page that plays a trajectory ((R,) times in s, (R, nq) SI configurations) in real
    time:
    meshcat's animation of every collision shape (Pinocchio's visualiser records its placements into each
    frame), two orange markers on the closest C-arm and table points of each frame, and a red one where they
    are in contact (play it from the control panel: Animations)."""
    import meshcat
    import meshcat.geometry as mg
    import meshcat.transformations as tf
    from meshcat.animation import Animation
    from pinocchio.visualize import MeshcatVisualizer

    step = max(float(np.min(np.diff(t))) if len(t) > 1 else 1.0, (t[-1] - t[0]) / MAX_FRAMES, 1e-3)
    times = np.arange(t[0], t[-1] + step / 2, step)
    index = np.minimum(np.searchsorted(t, times), len(t) - 1)
    frames = q[index]
    checker = CollisionChecker(robot) if clinic is None else clinic.checker(robot)
    with contextlib.redirect_stdout(io.StringIO()):
        viewer = meshcat.Visualizer()
    try:
        geometry = robot.collision_model.copy()
        for index_, obj in enumerate(geometry.geometryObjects):
            obj.meshColor = _colour(robot, index_, set(), 1.0)
        visualizer = MeshcatVisualizer(robot.model, geometry, geometry)
        visualizer.initViewer(viewer=viewer)
        visualizer.loadViewerModel(rootNodeName="carmkin/trajectory")
        visualizer.display(frames[0])
        marker = mg.MeshLambertMaterial(color=_hex(MARKER_RGBA))
        contact = mg.MeshLambertMaterial(color=_hex(CONTACT_RGBA))
        for side in ("carm", "table"):
            viewer[f"carmkin/closest/{side}"].set_object(mg.Sphere(0.02), marker)
        viewer["carmkin/contact"].set_object(mg.Sphere(0.05), contact)
        if clinic is not None:  # the patient rides on the table top, the cone on the end-effector
            _clinic_objects(viewer, "carmkin/clinic", robot, frames[0], clinic, False)
        animation = Animation(default_framerate=max(1, int(round(1.0 / step))))
        for k, qk in enumerate(frames):
            with animation.at_frame(viewer, k) as frame:
                visualizer.viewer = frame  # display() now records the placements into this frame
                visualizer.display(qk)
                pair, distance = checker.closest_pair(qk)
                result = checker.geometry_data.distanceResults[pair]
                points = (np.asarray(result.getNearestPoint1()), np.asarray(result.getNearestPoint2()))
                for side, point in zip(("carm", "table"), points):
                    frame[f"carmkin/closest/{side}"].set_transform(tf.translation_matrix(point))
                frame["carmkin/contact"].set_property("visible", "boolean", bool(distance <= 0))
                frame["carmkin/contact"].set_transform(tf.translation_matrix(points[0]))
                if clinic is not None:
                    table, ee = frames_in_world(robot, qk)
                    frame["carmkin/clinic/patient"].set_transform(table)
                    frame["carmkin/clinic/cone"].set_transform(ee)
        visualizer.viewer = viewer
        viewer.set_animation(animation, play=True, repetitions=1)
        _camera(viewer)
        return viewer.static_html()
    finally:
        _stop(viewer)


def _hex(rgba) -> int:
    return int(rgba[0] * 255) << 16 | int(rgba[1] * 255) << 8 | int(rgba[2] * 255)


def _camera(viewer) -> None:
    """The initial view: from the front right, above (meshcat's camera offset is in its Y-up frame)."""
    import meshcat.transformations as tf

    viewer["/Cameras/default"].set_transform(tf.translation_matrix(CAMERA_TARGET))
    offset = CAMERA_POSITION - CAMERA_TARGET
    viewer["/Cameras/default/rotated/<object>"].set_property("position", [offset[0], offset[2], -offset[1]])


def _stop(viewer) -> None:
    process: subprocess.Popen | None = getattr(getattr(viewer, "window", None), "server_proc", None)
    if process is not None and process.poll() is None:
        process.terminate()
        process.wait(timeout=10)


def _faces(shape, placement: np.ndarray) -> list[np.ndarray]:
    """Polygons ((k, 3) corners in the world) approximating one collision shape at ``placement``."""
    rotation, translation = placement[:3, :3], placement[:3, 3]
    if isinstance(shape, coal.Box):
        h = np.asarray(shape.halfSide)
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
        world = corners @ rotation.T + translation
        quads = [(0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5)]
        return [world[list(quad)] for quad in quads]
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 25), np.linspace(-1, 1, 13))
    if isinstance(shape, coal.Cylinder):
        local = np.stack([shape.radius * np.cos(u), shape.radius * np.sin(u), shape.halfLength * v], axis=-1)
    elif isinstance(shape, (coal.Ellipsoid, coal.Sphere)):
        radii = np.asarray(shape.radii) if isinstance(shape, coal.Ellipsoid) else np.full(3, shape.radius)
        polar = np.arccos(-v)
        local = (
            np.stack([np.sin(polar) * np.cos(u), np.sin(polar) * np.sin(u), np.cos(polar)], axis=-1) * radii
        )
    else:
        raise TypeError(f"no rendering for collision shape {type(shape).__name__}")
    world = local @ rotation.T + translation  # (13, 25, 3) grid
    return [
        np.array([world[i, j], world[i, j + 1], world[i + 1, j + 1], world[i + 1, j]])
        for i in range(world.shape[0] - 1)
        for j in range(world.shape[1] - 1)
    ]


def scene_png(
    robot: CarmTable, q: np.ndarray, path, title: str | None = None, clinic: Clinic | None = None
) -> None:
    """Write a static rendering of (N, nq) configurations (SI) to ``path`` (PNG): every face of every
    shape in one collection, so that matplotlib orders them by depth together (the patient's outline too, and
    the X-ray cone's lines, where ``clinic`` is given)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    q = np.atleast_2d(q)
    figure = plt.figure(figsize=(7, 6))
    axes = figure.add_subplot(projection="3d")
    alpha = 1.0 if len(q) == 1 else 0.35
    geometry = robot.collision_model
    data = pin.GeometryData(geometry)
    faces, colours, cones = [], [], []
    own = len(geometry.geometryObjects)
    for qi, touching in zip(q, contact_shapes(robot, q, clinic)):
        pin.forwardKinematics(robot.model, robot.data, qi)
        pin.updateGeometryPlacements(robot.model, robot.data, geometry, data)
        for index, obj in enumerate(geometry.geometryObjects):
            shape_faces = _faces(obj.geometry, data.oMg[index].homogeneous)
            faces += shape_faces
            colours += [_colour(robot, index, touching, alpha if index not in touching else 1.0)] * len(
                shape_faces
            )
        if clinic is not None:
            table, ee = frames_in_world(robot, qi)
            outline = clinic.patient.outline
            world = outline.vertices @ table[:3, :3].T + table[:3, 3]
            skin = CONTACT_RGBA if any(i >= own for i in touching) else SKIN_RGBA
            faces += list(world[outline.faces])
            colours += [np.array([*skin[:3], SKIN_RGBA[3] * (1.0 if len(q) == 1 else 0.6)])] * len(
                outline.faces
            )
            cones.append(clinic.cone() @ ee[:3, :3].T + ee[:3, 3])
    edges = np.array([(0, 0, 0, 0.15) if len(f) == 4 else (0, 0, 0, 0.0) for f in faces])
    # one vertex count for every face (a shorter one repeats its last vertex): matplotlib pads ragged faces
    # with uninitialised values, which its autoscaling then reads (an infinite axis limit, now and then)
    most = max(len(f) for f in faces)
    faces = [np.vstack([f, np.repeat(np.asarray(f)[-1:], most - len(f), axis=0)]) for f in faces]
    axes.add_collection3d(
        Poly3DCollection(faces, facecolors=colours, edgecolors=edges, linewidths=0.3, shade=True)
    )
    for cone in cones:
        for a, b in cone:
            axes.plot(*np.array([a, b]).T, color=CONE_RGBA[:3], linewidth=1.2)
    cloud = np.vstack(faces)
    centre, half = (cloud.max(0) + cloud.min(0)) / 2, (cloud.max(0) - cloud.min(0)).max() / 2
    for setter, c in zip((axes.set_xlim, axes.set_ylim, axes.set_zlim), centre):
        setter(c - half, c + half)
    axes.set_box_aspect((1, 1, 1))
    axes.view_init(elev=22, azim=-58)
    axes.set_xlabel("x (m)")
    axes.set_ylabel("y (m)")
    axes.set_zlabel("z (m)")
    if title:
        axes.set_title(title)
    figure.tight_layout()
    figure.savefig(path, dpi=110, format="png")
    plt.close(figure)


def describe(robot: CarmTable, rows: Sequence[int], q: np.ndarray, clinic: Clinic | None = None) -> list[str]:
    """One line per configuration: its row and the shapes in contact ('free' when none)."""
    checker = CollisionChecker(robot) if clinic is None else clinic.checker(robot)
    return [
        f"row {row}: " + (", ".join(sorted({checker.labels[i] for i in touching})) or "free")
        for row, touching in zip(rows, contact_shapes(robot, q, clinic))
    ]
