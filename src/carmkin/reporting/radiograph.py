"""Pictures of radiographs: the DRR as a radiograph reads (more attenuation brighter), with a scale bar in mm
at the isocentre and the patient's orientation (L/R, H/F: head and feet) where each axis shows in the
image."""

from __future__ import annotations

import numpy as np

from carmkin.imaging.geometry import View

#: An axis of the patient is marked when a 100 mm step along it moves the image by at least this share of the
#: step's magnified length (not when it runs along the beam).
MIN_SHOWN = 0.3
#: Patient directions in the CT's world frame (RAS+).
DIRECTIONS = {"L": (-1.0, 0.0, 0.0), "R": (1.0, 0.0, 0.0), "H": (0.0, 0.0, 1.0), "F": (0.0, 0.0, -1.0)}


def orientation_marks(view: View, isocentre_mm: np.ndarray) -> dict[str, np.ndarray]:
    """Letter -> unit image direction (column, row) of each patient direction that shows in the image."""
    base = view.project(np.asarray(isocentre_mm, dtype=float)[None])[0]
    step = 100.0 * view.magnification / view.detector_settings.pixel_mm
    marks = {}
    for letter, direction in DIRECTIONS.items():
        moved = view.project((np.asarray(isocentre_mm) + 100.0 * np.array(direction))[None])[0] - base
        if np.linalg.norm(moved) >= MIN_SHOWN * step:
            marks[letter] = moved / np.linalg.norm(moved)
    return marks


def radiograph_png(
    image: np.ndarray, view: View, isocentre_mm: np.ndarray, path, title: str, scale_mm: float = 20.0
) -> None:
    """Write one DRR (line integrals, (n, n)) to ``path`` (PNG) with a ``scale_mm`` bar at the isocentre and
    the orientation letters at the image's edge."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = image.shape[0]
    figure, axes = plt.subplots(figsize=(6, 6.4))
    low, high = np.percentile(image, [0.5, 99.5])
    axes.imshow(image, cmap="gray", vmin=low, vmax=high if high > low else low + 1.0, interpolation="nearest")
    axes.set_axis_off()
    pixels_per_mm = view.magnification / view.detector_settings.pixel_mm  # at the isocentre
    bar = scale_mm * pixels_per_mm
    x0, y0 = 0.06 * n, 0.94 * n
    axes.plot([x0, x0 + bar], [y0, y0], color="yellow", linewidth=3)
    axes.text(x0, y0 - 0.02 * n, f"{scale_mm:g} mm at the isocentre", color="yellow", fontsize=9)
    centre = (n - 1) / 2.0
    for letter, direction in orientation_marks(view, isocentre_mm).items():
        # the image's edge along the direction (0.44 n from the centre, inside the frame)
        reach = 0.44 * n / max(abs(direction[0]), abs(direction[1]))
        x, y = centre + direction * reach
        axes.text(x, y, letter, color="cyan", fontsize=16, fontweight="bold", ha="center", va="center")
    axes.set_title(title, fontsize=9)
    figure.tight_layout()
    figure.savefig(path, dpi=100, format="png")
    plt.close(figure)


def comparison_png(true: np.ndarray, answers: dict, scores: dict, title: str, path) -> None:
    """The requested view's DRR beside the DRRs of ``answers`` (name -> image: the best and the worst
    family's), and below each its difference from the requested one; ``scores``: each name's NCC."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    low, high = np.percentile(true, [0.5, 99.5])
    high = high if high > low else low + 1.0
    spread = max(float(np.abs(img - true).max()) for img in answers.values()) or 1.0
    figure, axes = plt.subplots(2, 1 + len(answers), figsize=(3.2 * (1 + len(answers)), 6.6))
    axes[0, 0].imshow(true, cmap="gray", vmin=low, vmax=high)
    axes[0, 0].set_title("requested view", fontsize=9)
    axes[1, 0].axis("off")
    for k, (name, image) in enumerate(answers.items(), 1):
        axes[0, k].imshow(image, cmap="gray", vmin=low, vmax=high)
        axes[0, k].set_title(f"{name}: NCC {scores[name]:.4f}", fontsize=9)
        axes[1, k].imshow(image - true, cmap="coolwarm", vmin=-spread, vmax=spread)
        axes[1, k].set_title(f"{name} - requested", fontsize=9)
    for ax in axes.ravel():
        ax.set_xticks([])
        ax.set_yticks([])
    figure.suptitle(title, fontsize=10)
    figure.tight_layout()
    figure.savefig(path, dpi=90, format="png")
    plt.close(figure)
