"""DRR and patient-collision benchmark: DiffDRR's trilinear renderer on carmkin's rays, against Siddon's exact
line integrals, for several CT spacings and both detector sizes; the patient-aware collision query against the
table-only one.

    python -m carmkin.bench.xray                       # the example CT, 128 and 256 pixels, 2 cores
    python -m carmkin.bench.xray --device cuda         # on a GPU: DRRs per second (GPU figures)
    python -m carmkin.bench.xray --voxels 2 --pixels 128 --views 4 --configurations 200   # a quick run

Views: seeded poses aimed at the patient (the isocentre within 30 mm of the body outline's centre, the angles
of planning.views with up to 5 deg of noise), 9 DoF. For each CT spacing (``--voxels``, mm; ``native``: the
CT's own) and detector (``--pixels``): the trilinear DRR's time per image (median over the views, one at a
time, and in one batch of all of them) and its normalised cross-correlation (NCC) with Siddon's image on the
same resampled volume and on the native CT. Collisions: seeded uniform 9-DoF configurations, ``collides`` and
``check`` per configuration, p50 and p99 (us), table only and with the patient. One JSON line per measurement,
then a Markdown table.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace

import numpy as np
from scipy.spatial.transform import Rotation

from carmkin.config import compose
from carmkin.imaging.drr import DrrRenderer, ncc
from carmkin.imaging.geometry import view_of
from carmkin.imaging.patient import Patient
from carmkin.imaging.settings import imaging
from carmkin.imaging.volume import load_ct
from carmkin.kinematics.collision import CollisionChecker
from carmkin.kinematics.robot import CarmTable
from carmkin.planning.settings import planning
from carmkin.settings import Params


def aimed_poses(patient: Patient, views: dict, n: int, seed: int) -> list[np.ndarray]:
    """``n`` end-effector placements ((4, 4), table-top m) aimed at the body: the views' angles (CW, CT, CO: R
    = Rx(CW) Ry(CT) Rz(CO)) with noise, the isocentre near the outline's centre."""
    rng = np.random.default_rng(seed)
    vertices = patient.outline.vertices
    centre = (vertices.min(axis=0) + vertices.max(axis=0)) / 2.0
    names = sorted(views)
    out = []
    for k in range(n):
        angles = views[names[k % len(names)]]
        cw, ct, co = (angles.get(j, 0.0) + rng.uniform(-5, 5) for j in ("CW", "CT", "CO"))
        placement = np.eye(4)
        placement[:3, :3] = Rotation.from_euler("XYZ", [cw, ct, co], degrees=True).as_matrix()
        placement[:3, 3] = centre + rng.uniform(-0.03, 0.03, 3)
        out.append(placement)
    return out


def time_renders(renderer: DrrRenderer, views: list, repeats: int) -> tuple[np.ndarray, float, float]:
    """Images, median seconds per image one at a time, seconds per image in one batch."""
    renderer.render(views[:1])  # warm-up
    single = []
    for v in views:
        for _ in range(repeats):
            start = time.perf_counter()
            renderer.render([v])
            single.append(time.perf_counter() - start)
    batch_renderer = renderer
    batch_renderer.settings = replace(renderer.settings, batch=len(views))
    start = time.perf_counter()
    images = batch_renderer.render(views)
    batch = (time.perf_counter() - start) / len(views)
    return images, float(np.median(single)), batch


def collision_times(patient: Patient, n: int, seed: int) -> dict:
    robot = CarmTable(9)
    q = robot.sample_uniform(np.random.default_rng(seed), n)
    out = {}
    for name, checker in (
        ("table", CollisionChecker(robot)),
        ("patient", CollisionChecker(robot, patient.obstacle)),
    ):
        for query in ("collides", "check"):
            call = checker.collides if query == "collides" else (lambda qi, c=checker: c.check(qi[None]))
            times = []
            for qi in q:
                start = time.perf_counter()
                call(qi)
                times.append(time.perf_counter() - start)
            p50, p99 = np.percentile(times, [50, 99]) * 1e6
            out[f"{query}_{name}_p50_us"], out[f"{query}_{name}_p99_us"] = float(p50), float(p99)
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--voxels", nargs="+", default=["native", "1", "1.5", "2", "3"])
    parser.add_argument("--pixels", nargs="+", type=int, default=[128, 256])
    parser.add_argument("--views", type=int, default=8)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--configurations", type=int, default=2000)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--seed", type=int, default=2026)
    args = parser.parse_args(argv)
    params = Params(compose([]))
    settings = imaging(params)
    volume = load_ct("example", settings.max_ct_mib)
    patient = Patient(volume, settings.placement)
    poses = aimed_poses(patient, planning(params).views, args.views, args.seed)
    rows = []
    for pixels in args.pixels:
        detector = settings.detector.with_pixels(pixels)
        views = [view_of(p, patient.ct_from_table, detector) for p in poses]
        body = patient.body_volume
        exact = DrrRenderer(body, replace(settings.drr, voxel_mm=1e-3), args.device, "siddon").render(views)
        for voxel in args.voxels:
            spacing = 1e-3 if voxel == "native" else float(voxel)
            drr = replace(settings.drr, voxel_mm=spacing, batch=1)
            trilinear = DrrRenderer(body, drr, args.device, "trilinear")
            images, single, batch = time_renders(trilinear, views, args.repeats)
            same = DrrRenderer(body, drr, args.device, "siddon").render(views)
            row = {
                "pixels": pixels,
                "voxel_mm": voxel,
                "volume": list(trilinear.volume.shape),
                "device": args.device,
                "trilinear_s": single,
                "trilinear_batch_s": batch,
                "ncc_siddon_same_min": min(ncc(a, b) for a, b in zip(images, same)),
                "ncc_siddon_native_min": min(ncc(a, b) for a, b in zip(images, exact)),
            }
            print(json.dumps(row), flush=True)
            rows.append(row)
    collisions = collision_times(patient, args.configurations, args.seed)
    print(json.dumps(collisions), flush=True)
    print_tables(rows, collisions)


SIDES = ("table", "patient")


def print_tables(rows: list[dict], collisions: dict) -> None:
    """The measurements as two Markdown tables."""
    columns = ["pixels", "CT spacing (mm)", "volume", "trilinear (s)", "per image, batch (s)"]
    columns += ["NCC vs Siddon, same", "NCC vs Siddon, native"]
    print("\n| " + " | ".join(columns) + " |\n" + "|---" * len(columns) + "|")
    for r in rows:
        volume = " x ".join(map(str, r["volume"]))
        times = f"{r['trilinear_s']:.3f} | {r['trilinear_batch_s']:.3f}"
        agreement = f"{r['ncc_siddon_same_min']:.5f} | {r['ncc_siddon_native_min']:.5f}"
        print(f"| {r['pixels']} | {r['voxel_mm']} | {volume} | {times} | {agreement} |")
    print("\n| query | table only p50 / p99 (us) | with the patient p50 / p99 (us) | ratio p50 / p99 |")
    print("|---|---|---|---|")
    for q in ("collides", "check"):
        t50, t99, p50, p99 = (collisions[f"{q}_{s}_{p}_us"] for s in SIDES for p in ("p50", "p99"))
        print(f"| {q} | {t50:.0f} / {t99:.0f} | {p50:.0f} / {p99:.0f} | {p50 / t50:.2f} / {p99 / t99:.2f} |")


if __name__ == "__main__":
    main()
