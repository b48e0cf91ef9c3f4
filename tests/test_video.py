"""``sb3_skewfit record-video``: an MP4 of a trained pixel agent, observation beside goal."""

import os
import sys

import numpy as np
import pytest
from cli_helpers import run_cli as _run_cli
from cli_helpers import tiny_pixel_args

from sb3_skewfit.video import FrameWriter, side_by_side

cv2 = pytest.importorskip("cv2")

ENV_ID = "SkewFit/VisualDoor-v0"
TINY = ["--eval-freq", "-1", "--verbose", "0", *tiny_pixel_args()]


def run_cli(args, cwd):
    return _run_cli(args, cwd, isolated_cache=True)


def test_record_video_of_a_trained_run(tmp_path):
    result = run_cli(["train", "--env", ENV_ID, "-n", "200", "-f", "logs", *TINY], tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    out = tmp_path / "door.mp4"
    result = run_cli(["record-video", "--env", ENV_ID, "-f", "logs", "-n", "2", "--scale", "3", "-o", str(out)], tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "wrote 202 frames of 2 episodes" in result.stdout
    capture = cv2.VideoCapture(str(out))
    assert int(capture.get(cv2.CAP_PROP_FRAME_COUNT)) == 202  # 100 steps + the last state, per episode
    ok, frame = capture.read()
    capture.release()
    assert ok and frame.shape == (48 * 3, (48 + 2 + 48) * 3, 3)
    # The last frames of the episodes as one titled PNG.
    sheet = tmp_path / "last.png"
    result = run_cli(
        ["record-video", "--env", ENV_ID, "-f", "logs", "-n", "3", "-o", str(out), "--last-frames", str(sheet)], tmp_path
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert f"wrote the last frames of 3 episodes (observation | goal) to {sheet}" in result.stdout
    image = cv2.imread(str(sheet))
    assert image is not None and image.shape[0] > 48 and image.shape[1] > 3 * 98
    result = run_cli(["record-video", "--env", ENV_ID, "-f", "logs", "--last-frames", "last.jpg"], tmp_path)
    assert result.returncode == 2 and "--last-frames must name a .png file" in result.stderr
    # Default output: the run folder's videos/.
    result = run_cli(["record-video", "--env", ENV_ID, "-f", "logs", "-n", "1"], tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    videos = tmp_path / "logs" / "sac" / "SkewFit-VisualDoor-v0_1" / "videos"
    assert [p.suffix for p in videos.iterdir()] == [".mp4"]


def test_record_video_without_a_run_is_one_line(tmp_path):
    result = run_cli(["record-video", "--env", ENV_ID, "-f", "logs"], tmp_path)
    assert result.returncode == 2
    errors = [line for line in result.stderr.splitlines() if "error" in line]
    assert len(errors) == 1 and "Traceback" not in result.stderr


def test_png_fallback_writes_frames_incrementally(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "cv2", None)  # no OpenCV: import fails
    obs = np.zeros((48, 48, 3), dtype=np.uint8)
    goal = np.full((48, 48, 3), 200, dtype=np.uint8)
    with FrameWriter(str(tmp_path / "v.mp4")) as writer:
        for i in range(3):
            writer.write(side_by_side(obs, goal, scale=2))
            assert len(os.listdir(tmp_path / "v_frames")) == i + 1
    assert writer.kind == "png" and writer.n_frames == 3
    from PIL import Image

    frame = np.asarray(Image.open(tmp_path / "v_frames" / "frame_000000.png"))
    assert frame.shape == (96, 196, 3) and frame[0, 0, 0] == 0 and frame[0, -1, 0] == 200 and frame[0, 97, 0] == 255
