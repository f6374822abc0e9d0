"""Digitally reconstructed radiographs with DiffDRR's renderers (``diffdrr.renderers``: Siddon's exact line
integrals, or trilinear samples along each ray), on rays carmkin builds from the robot's geometry
(:mod:`carmkin.imaging.geometry`): DiffDRR's own detector and pose conventions are not used.

The CT becomes linear attenuation, mu = mu_water (1 + HU / 1000) clipped at 0 (1/mm), so a pixel's value is
the line integral of mu along its ray from the source to the pixel (dimensionless; the transmitted share is
exp(-value)). Per batch of images the volume is cropped to the beams' bounding box, and the trilinear sample
count follows from the rays' length inside it and ``drr.step_voxels``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from carmkin.imaging.geometry import View
from carmkin.imaging.settings import DrrSettings
from carmkin.imaging.volume import CtVolume

#: Samples (rays x points) one renderer call holds at most (memory: about 50 bytes each).
MAX_SAMPLES = 8_000_000


def ncc(a: np.ndarray, b: np.ndarray) -> float:
    """Normalised cross-correlation of two images (1: the same up to gain and offset; 0 where one is flat)."""
    a, b = a.ravel() - a.mean(), b.ravel() - b.mean()
    norms = np.linalg.norm(a) * np.linalg.norm(b)
    return float(a @ b / norms) if norms > 0 else 0.0


def attenuation(hu: np.ndarray, mu_water_per_mm: float) -> np.ndarray:
    """Linear attenuation (1/mm) of Hounsfield units: mu_water (1 + HU / 1000), at least 0."""
    return np.clip(mu_water_per_mm * (1.0 + np.asarray(hu, dtype=np.float32) / 1000.0), 0.0, None).astype(
        np.float32
    )


def _box_alphas(source: np.ndarray, targets: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Entry and exit (fractions of source -> target) of each ray in the index box [-0.5, upper - 0.5]."""
    direction = targets - source
    with np.errstate(divide="ignore", invalid="ignore"):
        a = (-0.5 - source) / direction
        b = (upper - 0.5 - source) / direction
    low = np.where(np.isfinite(a), np.minimum(a, b), -np.inf)
    high = np.where(np.isfinite(a), np.maximum(a, b), np.inf)
    return np.clip(low.max(axis=-1), 0.0, 1.0), np.clip(high.min(axis=-1), 0.0, 1.0)


class DrrRenderer:
    """Renders views of one CT: ``volume`` resampled to ``settings.voxel_mm`` where it is finer, as
    attenuation; ``device``: torch's (``cpu`` or ``cuda``)."""

    def __init__(
        self, volume: CtVolume, settings: DrrSettings, device: str = "cpu", renderer: str | None = None
    ):
        import torch

        self.settings = settings
        self.renderer_name = renderer or settings.renderer
        self.volume = volume.resampled(settings.voxel_mm)
        self.device = torch.device(device)
        self.mu = torch.from_numpy(attenuation(self.volume.hu, settings.mu_water_per_mm)).to(self.device)
        self.index_from_world = np.linalg.inv(self.volume.affine)
        attenuating = np.argwhere(self.mu.cpu().numpy() > 0)  # the box outside which every voxel is 0
        self.support = (
            (attenuating.min(axis=0), attenuating.max(axis=0) + 1)
            if len(attenuating)
            else (np.zeros(3, dtype=int), np.zeros(3, dtype=int))
        )
        self.step_mm = settings.step_voxels * float(self.volume.spacing_mm.min())

    def _renderer(self):
        from diffdrr.renderers import Siddon, Trilinear

        return Trilinear() if self.renderer_name == "trilinear" else Siddon()

    def _to_index(self, world: np.ndarray) -> np.ndarray:
        return world @ self.index_from_world[:3, :3].T + self.index_from_world[:3, 3]

    def crop_box(self, views: Sequence[View]) -> tuple[np.ndarray, np.ndarray]:
        """Index bounds [lower, upper) of the volume's part inside the beams of ``views`` (each beam: the
        pyramid from the source to the detector): the box's corners inside a beam, and the stretches inside
        the box of the rays to the detector's border (every 1/32 of a side) and centre, plus 2 voxels; within
        the box of the voxels that attenuate (mu > 0)."""
        shape = np.array(self.volume.shape)
        corners = np.array([[a, b, c] for a in (0, 1) for b in (0, 1) for c in (0, 1)]) * (shape - 1)
        world_corners = self.volume.to_world(corners)
        lower, upper = shape.copy(), np.zeros(3, dtype=int)
        t = np.linspace(-1.0, 1.0, 33)
        border = np.vstack(
            [np.column_stack([t, np.full_like(t, e)]) for e in (-1, 1)]
            + [np.column_stack([np.full_like(t, e), t]) for e in (-1, 1)]
            + [np.zeros((1, 2))]
        )
        for v in views:
            half = v.detector_settings.detector_mm / 2.0
            rays = v.detector + half * (border[:, :1] * v.columns + border[:, 1:] * v.rows)
            source, targets = self._to_index(v.source), self._to_index(rays)
            enter, leave = _box_alphas(source, targets, shape)
            hit = leave > enter
            ends = [source + a[hit, None] * (targets[hit] - source) for a in (enter, leave)]
            pixel = v.project(world_corners)
            n = v.detector_settings.pixels
            depth = (world_corners - v.source) @ np.cross(v.columns, v.rows)
            within = np.all((pixel > -0.5) & (pixel < n - 0.5), axis=1) & (depth > 0)
            points = np.vstack([*ends, corners[within]])
            if len(points):
                lower = np.minimum(lower, np.floor(points.min(axis=0)).astype(int) - 2)
                upper = np.maximum(upper, np.ceil(points.max(axis=0)).astype(int) + 3)
        return np.clip(lower, self.support[0], self.support[1]), np.clip(
            upper, self.support[0], self.support[1]
        )

    def render(self, views: Sequence[View]) -> np.ndarray:
        """(N, n, n) line integrals of mu (dimensionless) of ``views``, each row-major as its pixels."""
        out = []
        for start in range(0, len(views), self.settings.batch):
            out.append(self._render_batch(views[start : start + self.settings.batch]))
        return np.concatenate(out) if out else np.zeros((0, 0, 0), dtype=np.float32)

    def _render_batch(self, views: Sequence[View]) -> np.ndarray:
        import torch

        n = views[0].detector_settings.pixels
        lower, upper = self.crop_box(views)
        if np.any(upper <= lower):
            return np.zeros((len(views), n, n), dtype=np.float32)  # no beam meets the CT
        box = tuple(slice(int(a), int(b)) for a, b in zip(lower, upper))
        density = self.mu[box].contiguous()
        sources = np.stack([self._to_index(v.source) - lower for v in views])[:, None]
        world_targets = np.stack([v.pixel_centres() for v in views])
        targets = self._to_index(world_targets) - lower
        lengths = np.linalg.norm(world_targets - np.stack([v.source for v in views])[:, None], axis=-1)
        renderer = self._renderer()
        images = np.empty((len(views), n * n), dtype=np.float32)
        size = np.array(density.shape)
        enter, leave = _box_alphas(sources, targets, size)
        valid = leave > enter
        if not valid.any():
            return np.zeros((len(views), n, n), dtype=np.float32)
        a0, a1 = float(enter[valid].min()), float(leave[valid].max())
        points = 2
        if self.renderer_name == "trilinear":  # samples every step_mm (or closer) along the longest ray
            points = max(2, math.ceil((a1 - a0) * float(lengths.max()) / self.step_mm) + 1)
        chunk = max(
            1,
            MAX_SAMPLES // (len(views) * (points if self.renderer_name == "trilinear" else int(size.sum()))),
        )
        to = dict(dtype=torch.float32, device=self.device)
        with torch.no_grad():
            for first in range(0, n * n, chunk):
                part = slice(first, min(first + chunk, n * n))
                source = torch.as_tensor(sources, **to)
                target = torch.as_tensor(targets[:, part], **to)
                img = torch.as_tensor(lengths[:, part], **to)[:, None]
                if self.renderer_name == "trilinear":
                    alphas = dict(alphamin=torch.tensor(a0, **to), alphamax=torch.tensor(a1, **to))
                    result = renderer(density, source, target, img, n_points=points, **alphas)
                else:
                    result = renderer(density, source, target, img)
                images[:, part] = result[:, 0].cpu().numpy()
        return images.reshape(len(views), n, n)
