"""``sb3_skewfit record-video``: an MP4 of a trained agent (pixels or state), observation beside goal."""

import json
import os
import sys

import numpy as np
import pytest
from cli_helpers import run_cli as _run_cli
from cli_helpers import tiny_pixel_args

from sb3_skewfit.zoo.video import FrameWriter, side_by_side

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
    # A pixel model sees its env's 48x48 frames: no other size.
    result = run_cli(["record-video", "--env", ENV_ID, "-f", "logs", "--image-size", "96", "-o", str(out)], tmp_path)
    assert result.returncode == 2 and "image_size is for models trained on the state" in result.stderr
    # Default output: the run folder's videos/.
    result = run_cli(["record-video", "--env", ENV_ID, "-f", "logs", "-n", "1"], tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    videos = tmp_path / "logs" / "sac" / "SkewFit-VisualDoor-v0_1" / "videos"
    name = "final-model-sac-SkewFit-VisualDoor-v0"
    assert sorted(p.name for p in videos.iterdir()) == [f"{name}.mp4", f"{name}_episodes.json"]
    # A pixel model's episodes: the metric and the door's true goal and final angle.
    (episode,) = json.loads((videos / f"{name}_episodes.json").read_text())["episodes"]
    assert episode["length"] == 100 and {"angle_difference", "desired_goal", "achieved_goal"} <= set(episode)


def test_record_video_of_a_state_skewfit_run(tmp_path):
    # State Skew-Fit (an MLP VAE over the achieved goals, exploration goals from p_skewed): the
    # policy acts on the state; the video images the scene and the goal state.
    env_id = "SkewFit/Pusher-v0"
    vae = "vae_kwargs=dict(hidden_sizes=[16, 16]), entropy_samples=100"
    args = ["train", "--env", env_id, "-n", "200", "-f", "logs", "--eval-freq", "-1", "--verbose", "0"]
    args += ["--final-eval-episodes", "1", "--num-threads", "1", "-params", "policy_kwargs:dict(net_arch=[16,16])"]
    args += ["learning_starts:100", "batch_size:32", "gradient_steps:1"]
    schedule = "schedule=[dict(until=None, every=100, batches=3)]"
    args += [f"callback:[{{'sb3_skewfit.callbacks.VAETrainingCallback': dict({schedule}, {vae})}}]"]
    result = run_cli(args, tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    assert (tmp_path / "logs" / "sac" / "SkewFit-Pusher-v0_1" / "vae.pt").is_file()  # a state Skew-Fit run
    out, sheet = tmp_path / "pusher.mp4", tmp_path / "last.png"
    args = ["record-video", "--env", env_id, "-f", "logs", "-n", "2", "--scale", "2", "-o", str(out)]
    args += ["--last-frames", str(sheet)]
    result = run_cli(args, tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    steps = 50  # the pusher's time limit
    assert f"wrote {2 * (steps + 1)} frames of 2 episodes" in result.stdout
    assert "puck_distance" in result.stdout and "state_reward" not in result.stdout
    capture = cv2.VideoCapture(str(out))
    assert int(capture.get(cv2.CAP_PROP_FRAME_COUNT)) == 2 * (steps + 1)
    frames = []
    for _ in range(2):
        ok, frame = capture.read()
        assert ok and frame.shape == (48 * 2, (48 + 2 + 48) * 2, 3)
        frames.append(frame)
    capture.release()
    observation, goal = frames[0][:, : 48 * 2], frames[0][:, 50 * 2 :]
    assert observation.std() > 5 and goal.std() > 5  # rendered scenes, not blank frames
    assert np.abs(observation.astype(int) - goal.astype(int)).mean() > 0.5  # the goal state is not the start
    assert cv2.imread(str(sheet)) is not None


def test_record_video_of_the_ant_at_a_chosen_size(tmp_path):
    # The Ant (a state task): frames from the camera above the arena, at --image-size pixels.
    env_id = "SkewFit/AntGoal-v0"
    args = ["train", "--algo", "sac", "--env", env_id, "--variant", "her", "-n", "320", "-f", "logs"]
    args += ["--eval-freq", "-1", "--final-eval-episodes", "1", "--verbose", "0", "--num-threads", "1"]
    args += ["-params", "policy_kwargs:dict(net_arch=[16,16])", "learning_starts:310", "batch_size:32"]
    result = run_cli(args, tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    out = tmp_path / "ant.mp4"
    args = ["record-video", "--env", env_id, "-f", "logs", "-n", "1", "--image-size", "64", "--scale", "1", "-o", str(out)]
    result = run_cli(args, tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "wrote 301 frames of 1 episodes" in result.stdout and "xy_distance" in result.stdout  # 300 steps
    # Beside the video: each episode's final metrics and its true goal and end position.
    (episode,) = json.loads((tmp_path / "ant_episodes.json").read_text())["episodes"]
    assert episode["length"] == 300 and len(episode["desired_goal"]) == 2
    assert np.linalg.norm(np.subtract(episode["achieved_goal"], episode["desired_goal"])) == pytest.approx(
        episode["xy_distance"], abs=1e-5
    )
    capture = cv2.VideoCapture(str(out))
    ok, frame = capture.read()
    capture.release()
    assert ok and frame.shape == (64, 64 + 2 + 64, 3)
    for size in ("4", "2000"):
        result = run_cli([*args[:-2], "--image-size", size], tmp_path)
        assert result.returncode == 2 and "image_size must be in [8, 1024]" in result.stderr


def test_record_video_of_a_scene_less_env_is_one_line(tmp_path):
    # Four Rooms is not a MuJoCo scene: nothing to image.
    args = ["train", "--env", "SkewFit/FourRooms-v0", "--variant", "her", "-n", "100", "-f", "logs"]
    args += ["--eval-freq", "-1", "--verbose", "0", "--final-eval-episodes", "1", "-params", "learning_starts:50"]
    args += ["policy_kwargs:dict(net_arch=[32,32])", "batch_size:64"]
    result = run_cli(args, tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    result = run_cli(["record-video", "--env", "SkewFit/FourRooms-v0", "-f", "logs"], tmp_path)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "record-video images MuJoCo scenes; SkewFit/FourRooms-v0 is not one" in result.stderr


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
