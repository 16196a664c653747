"""Animations: a GIF with the expected number of frames, MP4 through imageio-ffmpeg, clear errors."""

import sys

import numpy as np
import pytest
from PIL import Image

import herdkit as hk
from herdkit import animation
from herdkit.cli import main


@pytest.fixture(scope="module")
def traj():
    p = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=1.0)
    return hk.simulate(p, [[0.7071, 0.7071], [-0.3535, 0.3535]], 10.0, t_eval=np.linspace(0.0, 10.0, 101))


@pytest.mark.parametrize("frame", ["xy", "uv"])
def test_gif_has_the_expected_frame_count(traj, tmp_path, frame):
    path = tmp_path / f"run_{frame}.gif"
    info = traj.animate(path, frame=frame, frames=12, fps=10, dpi=40)
    assert info.n_frames == 12 and info.path == path
    with Image.open(path) as im:
        assert im.format == "GIF" and im.n_frames == 12
        assert im.info["duration"] == 100  # 10 fps
    assert [p.name for p in tmp_path.iterdir()] == [path.name]  # no temporary left


def test_frames_never_exceed_samples(traj, tmp_path):
    short = hk.simulate(traj.params, [[0.7071, 0.7071]], 1.0, t_eval=np.linspace(0.0, 1.0, 5))
    info = short.animate(tmp_path / "s.gif", dpi=30)
    with Image.open(info.path) as im:
        assert im.n_frames == 5 == info.n_frames


def test_mp4_through_imageio_ffmpeg(traj, tmp_path):
    import imageio_ffmpeg  # noqa: F401  (the video extra, part of the test extra: a missing one fails, never skips)
    info = traj.animate(tmp_path / "run.mp4", frames=8, dpi=40)
    data = info.path.read_bytes()
    assert info.n_frames == 8 and b"ftyp" in data[:64]


def test_mp4_without_ffmpeg_names_the_extra(traj, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import fails
    with pytest.raises(animation.MissingVideoBackend, match=r'pip install "herdkit\[video\]"'):
        traj.animate(tmp_path / "run.mp4")
    assert list(tmp_path.iterdir()) == []


def test_bad_arguments(traj, tmp_path):
    with pytest.raises(ValueError, match="gif or .mp4"):
        traj.animate(tmp_path / "run.avi")
    with pytest.raises(ValueError, match="frame"):
        traj.animate(tmp_path / "run.gif", frame="rpsi")
    with pytest.raises(ValueError, match="frames"):
        traj.animate(tmp_path / "run.gif", frames=1)


def test_limit_circles_come_from_the_equilibria(traj):
    names = {name: r for name, r, _ in animation._limit_circles(traj)}
    eq = hk.equilibria(traj.params, kappa=traj.kappa)[0]
    assert names["limit cycle r*"] == eq.r and names["pursuer limit R*"] == eq.pursuer_radius


def test_cli_simulate_animate(tmp_path, capsys, monkeypatch):
    gif = tmp_path / "herd.gif"
    code = main(["simulate", "--t-final", "4", "--samples", "9", "--animate", str(gif)])
    out, err = capsys.readouterr()
    assert code == 0 and "animated" in out
    with Image.open(gif) as im:
        assert im.n_frames == 9
    code = main(["simulate", "--t-final", "4", "--animate", str(tmp_path / "herd.webm")])
    _, err = capsys.readouterr()
    assert code == 2 and ".gif or .mp4" in err
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)
    code = main(["simulate", "--t-final", "4", "--animate", str(tmp_path / "herd.mp4")])
    _, err = capsys.readouterr()
    assert code == 2 and 'pip install "herdkit[video]"' in err and err.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["herd.gif"]
