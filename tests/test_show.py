"""``carmkin show``: a self-contained 3D page that renders offline in headless Chromium, a PNG, and clear
refusals."""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from carmkin.cli.main import main
from carmkin.kinematics.collision import CollisionChecker
from carmkin.reporting.scene import CARM_RGBA, CONTACT_RGBA


def colliding_and_free(robot, seed=1):
    """One colliding and one free configuration (seeded draws)."""
    q = robot.sample_uniform(np.random.default_rng(seed), 200)
    collides = CollisionChecker(robot).check(q).collides
    return q[np.flatnonzero(collides)[0]], q[np.flatnonzero(~collides)[0]]


def share_near(image: np.ndarray, rgba, tol: int = 40) -> float:
    """Share of the pixels within ``tol`` (per channel, 0-255) of a colour, or of its shaded versions."""
    rgb = np.array(rgba[:3]) * 255
    pixels = image[..., :3].astype(float)
    # shading scales a colour: compare the direction of the pixel's colour as well as its distance
    scale = (pixels @ rgb) / max(rgb @ rgb, 1e-9)
    close = np.abs(pixels - scale[..., None] * rgb).max(axis=-1) < tol
    return float((close & (scale > 0.3)).mean())


@pytest.fixture(scope="module")
def joint_file(tmp_path_factory, robots):
    """A file as `carmkin ik` writes it: joints plus extra columns, one unreachable row with empty joints."""
    robot = robots[9]
    hit, free = colliding_and_free(robot)
    frame = pd.DataFrame(robot.from_si(np.stack([hit, free])), columns=list(robot.codes))
    frame["status"] = ["collides", "ok"]
    frame.loc[2] = [np.nan] * robot.nq + ["unreachable"]
    path = tmp_path_factory.mktemp("show") / "joints.csv"
    frame.to_csv(path, index=False)
    return path


def test_show_writes_a_page_and_a_png_naming_the_contacts(tmp_path, joint_file, capsys):
    page, png = tmp_path / "scene.html", tmp_path / "scene.png"
    args = ["show", "--dof", "9", "--input", str(joint_file), "--output", str(page), "--png", str(png)]
    assert main(args) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("row 1: ") and "CArm_" in lines[0] and "Table_" in lines[0]
    assert lines[1] == "row 2: free" and not any(line.startswith("row 3") for line in lines)  # row 3: empty
    html = page.read_text()
    assert "<script" in html and 'src="http' not in html  # the viewer is embedded, nothing to download
    image = np.asarray(Image.open(png).convert("RGB"))
    assert share_near(image, CONTACT_RGBA) > 0.002 and share_near(image, CARM_RGBA) > 0.01


def screenshot(page, shot, budget_ms: int = 5000) -> np.ndarray:
    """The page rendered by headless Chromium, offline, after ``budget_ms`` of virtual time."""
    chromium = shutil.which("chromium")
    assert chromium, "Debian's chromium is needed (make test installs it: `apt-get install chromium`)"
    subprocess.run(
        [
            chromium,
            "--headless",
            "--no-sandbox",
            "--enable-unsafe-swiftshader",
            "--use-angle=swiftshader",
            "--host-resolver-rules=MAP * ~NOTFOUND",  # offline: no host name resolves
            "--window-size=800,600",
            f"--virtual-time-budget={budget_ms}",
            f"--screenshot={shot}",
            page.as_uri(),
        ],
        check=True,
        capture_output=True,
        timeout=120,
    )
    return np.asarray(Image.open(shot).convert("RGB"))


def test_the_page_renders_offline_in_headless_chromium(tmp_path, joint_file):
    page = tmp_path / "scene.html"
    assert main(["show", "--dof", "9", "--input", str(joint_file), "--output", str(page), "--rows", "1"]) == 0
    image = screenshot(page, tmp_path / "shot.png")
    assert len(np.unique(image.reshape(-1, 3), axis=0)) > 200  # not blank
    assert share_near(image, CONTACT_RGBA) > 0.002  # the colliding shapes, highlighted
    assert share_near(image, CARM_RGBA) > 0.01  # the C-arm


def test_a_trajectory_plays_as_an_animation(tmp_path, capsys):
    """`carmkin plan`'s output: the page animates it (two moments of virtual time show the C-arm in two
    places), the PNG ghosts frames spread over it, and the summary line counts its rows."""
    tour = tmp_path / "tour.csv"
    tour.write_text("view,CL,CV\nAP,-0.3,0\nlateral,-0.3,0\n")
    trajectory, page, png = tmp_path / "trajectory.csv", tmp_path / "play.html", tmp_path / "play.png"
    assert (
        main(["plan", "--dof", "9", "--input", str(tour), "--output", str(trajectory), "--no-progress"]) == 0
    )
    capsys.readouterr()
    args = ["show", "--dof", "9", "--input", str(trajectory), "--output", str(page), "--png", str(png)]
    assert main(args) == 0
    rows = len(pd.read_csv(trajectory))
    said = capsys.readouterr().out
    assert said.startswith(f"trajectory: {rows} rows, ") and "no row in contact" in said
    early, late = screenshot(page, tmp_path / "early.png", 300), screenshot(page, tmp_path / "late.png", 9000)
    assert share_near(early, CARM_RGBA) > 0.01 and share_near(late, CARM_RGBA) > 0.01
    moved = np.abs(early.astype(int) - late.astype(int)).max(axis=-1) > 40
    assert moved.mean() > 0.005  # the C turned from AP to lateral between the two moments
    assert share_near(np.asarray(Image.open(png).convert("RGB")), CARM_RGBA) > 0.01


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--output", "scene.png"], "--output scene.png: expected a .html file name"),
        (["--output", "scene.html", "--rows", "7"], "--rows [7]: "),
        (["--output", "scene.html", "--rows", "a"], "expected data row numbers separated by commas"),
        (["--output", "scene.html", "--dof", "5"], "joint columns ['CL', 'TV', 'TL', 'TT'] are not joints"),
    ],
)
def test_show_refuses_bad_requests_before_writing(tmp_path, joint_file, capsys, monkeypatch, extra, message):
    monkeypatch.chdir(tmp_path)
    args = ["show", "--dof", "9", "--input", str(joint_file), *extra]
    with pytest.raises(SystemExit) as exit_info:
        main(args)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not list(tmp_path.glob("scene*"))
