"""Videos of a trained goal-conditioned agent: each frame is the observation beside its goal image.

:func:`record_video` loads a trained model (an rl_zoo3 run folder's model zip) and runs episodes
with the deterministic policy:

- a model trained from pixels acts on latents: the image env goes through a
  :class:`~sb3_skewfit.vec_env.LatentGoalVecEnv` with the VAE saved with the model
  (``<model>_vae.pt`` beside a checkpoint, or the run's ``vae.pt``);
- a model trained on the true state (SAC + HER, or Skew-Fit with a state density model) acts on
  the state env, which an :class:`~sb3_skewfit.envs.image_goal.ImageGoalWrapper` images for the
  video (the scene and the goal state); no VAE is needed.

It writes an MP4 (``cv2.VideoWriter``, ``mp4v``). Where OpenCV cannot write it, the frames go to a
folder of PNG files instead. Frames are written as they are produced, so long videos need no more
memory than one frame.
"""

from __future__ import annotations

import os
from collections.abc import Generator
from typing import Any, cast

import numpy as np

SEPARATOR = 2  # white pixels between observation and goal (before upscaling)


def side_by_side(observation: np.ndarray, goal: np.ndarray, scale: int = 4) -> np.ndarray:
    """One HWC uint8 RGB frame: ``observation | goal``, upscaled ``scale`` times (nearest)."""
    sep = np.full((observation.shape[0], SEPARATOR, 3), 255, dtype=np.uint8)
    frame = np.concatenate([observation, sep, goal], axis=1)
    return np.repeat(np.repeat(frame, scale, axis=0), scale, axis=1)


class FrameWriter:
    """Writes RGB frames one at a time: an MP4 through OpenCV, else PNG files in a folder.

    :param path: the ``.mp4`` file; the PNG fallback writes ``<path without .mp4>_frames/``
    :param fps: frames per second of the MP4
    """

    def __init__(self, path: str, fps: int = 20):
        self.path, self.fps = path, int(fps)
        self.kind: str | None = None
        self.n_frames = 0
        self._writer: Any = None
        self._cv2: Any = None

    def _open(self, frame: np.ndarray) -> None:
        folder = os.path.dirname(os.path.abspath(self.path))
        os.makedirs(folder, exist_ok=True)
        try:
            import cv2

            writer = cv2.VideoWriter(self.path, cv2.VideoWriter.fourcc(*"mp4v"), self.fps, (frame.shape[1], frame.shape[0]))
            if writer.isOpened():
                self._writer, self._cv2, self.kind = writer, cv2, "mp4"
                return
            writer.release()
        except ImportError:
            pass
        # No usable MP4 codec: one PNG per frame, still written incrementally.
        self.path = os.path.splitext(self.path)[0] + "_frames"
        os.makedirs(self.path, exist_ok=True)
        self.kind = "png"

    def write(self, frame: np.ndarray) -> None:
        if self.kind is None:
            self._open(frame)
        if self.kind == "mp4":
            self._writer.write(self._cv2.cvtColor(np.ascontiguousarray(frame), self._cv2.COLOR_RGB2BGR))
        else:
            from PIL import Image

            Image.fromarray(frame).save(os.path.join(self.path, f"frame_{self.n_frames:06d}.png"))
        self.n_frames += 1

    def close(self) -> None:
        if self._writer is not None:
            self._writer.release()
            self._writer = None

    def __enter__(self) -> FrameWriter:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


# One item per recorded frame: (observation image, goal image, the episode's final metrics on its
# last frame, else None).
Frames = Generator[tuple[np.ndarray, np.ndarray, "dict[str, Any] | None"], None, None]


def _final_metrics(info: dict[str, Any]) -> dict[str, Any]:
    """The env's true-state metrics in a final step's info (e.g. angle_difference, App. D), and the
    true goal and achieved goal vectors (``desired_goal``, ``achieved_goal``) where the info has them."""
    metrics: dict[str, Any] = {
        k: float(v) for k, v in info.items() if isinstance(v, (float, np.floating)) and not k.startswith("state_")
    }
    for name in ("desired_goal", "achieved_goal"):
        if f"state_{name}" in info:
            metrics[name] = np.asarray(info[f"state_{name}"], dtype=np.float64).tolist()
    return metrics


def _latent_agent_frames(venv: Any, model_path: str, algo: str, seed: int, vae_path: str | None) -> Frames:
    """Frames of a pixel-trained model acting on latents of the image env ``venv``."""
    from rl_zoo3 import ALGOS

    from sb3_skewfit.vae import ConvVAE
    from sb3_skewfit.vae.checkpoint import find_vae_checkpoint, load_vae
    from sb3_skewfit.vec_env import LatentGoalVecEnv

    vae, _ = load_vae(vae_path or find_vae_checkpoint(model_path), device="cpu")
    # A pixel model's VAE: a ConvVAE.
    env = LatentGoalVecEnv(venv, latent_dim=vae.latent_dim, vae=cast(ConvVAE, vae), device="cpu", seed=seed)
    try:
        # The policy only: a small buffer instead of the training one (its frames are not needed).
        model = ALGOS[algo].load(model_path, env=env, device="cpu", custom_objects={"buffer_size": 1000, "learning_starts": 0})
        obs = env.reset()
        while True:
            assert env.frames is not None and env.goal_frames is not None
            yield env.frames[0], env.goal_frames[0], None
            action, _ = model.predict(obs, deterministic=True)
            obs, _, dones, infos = env.step(action)
            if dones[0]:
                frames = infos[0]["frames"]
                yield frames["next"], frames["goal"], _final_metrics(infos[0])  # the episode's last state
    finally:
        env.close()


def _state_agent_frames(env: Any, env_id: str, model_path: str, algo: str, seed: int, image_size: int) -> Frames:
    """Frames of a state-trained model: it acts on the vectors of the state env ``env``, an
    ImageGoalWrapper renders the scene and the goal state (``image_size`` pixels square)."""
    from rl_zoo3 import ALGOS

    from sb3_skewfit.envs.image_goal import ImageGoalWrapper

    try:
        imaged = ImageGoalWrapper(env, image_size=image_size)
    except TypeError as e:
        env.close()
        raise TypeError(f"record-video images MuJoCo scenes; {env_id} is not one ({e})") from None
    try:
        # Only the policy acts: load it without the run's (HER / Skew-Fit) replay buffer.
        no_buffer: dict[str, Any] = {
            "replay_buffer_class": None,
            "replay_buffer_kwargs": {},
            "buffer_size": 1,
            "learning_starts": 0,
        }
        model = ALGOS[algo].load(model_path, device="cpu", custom_objects=no_buffer)
        images, info = imaged.reset(seed=seed)
        while True:
            yield images["observation"], images["desired_goal"], None
            state = {key: info[f"state_{key}"] for key in ("observation", "achieved_goal", "desired_goal")}
            action, _ = model.predict(state, deterministic=True)
            images, _, terminated, truncated, info = imaged.step(action)
            if terminated or truncated:
                yield images["observation"], images["desired_goal"], _final_metrics(info)
                images, info = imaged.reset()
    finally:
        imaged.close()


def record_video(
    model_path: str,
    env_id: str,
    out_path: str,
    algo: str = "sac",
    n_episodes: int = 1,
    env_kwargs: dict[str, Any] | None = None,
    scale: int = 4,
    fps: int = 20,
    seed: int = 0,
    vae_path: str | None = None,
    image_size: int | None = None,
) -> dict[str, Any]:
    """Run ``n_episodes`` with the deterministic policy and write them as one video.

    :param model_path: the model zip
    :param env_id: the env the model was trained on: an image goal env (e.g.
        ``SkewFit/VisualDoor-v0``; the model acts on latents) or a state goal env of a MuJoCo scene
        (e.g. ``SkewFit/Pusher-v0``; imaged for the video)
    :param out_path: the ``.mp4`` to write
    :param algo: the rl_zoo3 algorithm name of the model
    :param n_episodes: episodes to record
    :param env_kwargs: keyword arguments of the env
    :param scale: upscaling factor of the frames
    :param fps: frames per second
    :param seed: seed of the env
    :param vae_path: the VAE checkpoint of a pixel model; None finds the one saved with the model
        (state models need none)
    :param image_size: side in pixels of the frames rendered for a state-trained model (None: 48,
        the paper's size; e.g. 128 to make out the ant of ``SkewFit/AntGoal-v0``). A pixel model
        sees its env's own frames: for it this must be None
    :return: ``{"path", "kind" ("mp4" or "png"), "n_frames", "episodes": [{"length", metrics...,
        "desired_goal", "achieved_goal" (the true goal vectors at the end)}],
        "last_frames": [the last frame of each episode, observation beside goal]}``
    """
    import gymnasium as gym
    from rl_zoo3 import ALGOS
    from stable_baselines3.common.vec_env import DummyVecEnv

    import sb3_skewfit.envs  # noqa: F401  (registers the SkewFit/ envs)
    from sb3_skewfit.latent import is_frame_space

    if int(n_episodes) < 1:
        raise ValueError(f"n_episodes must be >= 1, got {n_episodes!r}")
    if int(scale) < 1:
        raise ValueError(f"scale must be >= 1, got {scale!r}")
    if image_size is not None and not 8 <= int(image_size) <= 1024:
        raise ValueError(f"image_size must be in [8, 1024], got {image_size!r}")
    if not os.path.isfile(model_path):
        raise FileNotFoundError(f"model {model_path} does not exist")
    if algo not in ALGOS:
        raise ValueError(f"unknown algo {algo!r}: use one of {sorted(ALGOS)}")
    env = gym.make(env_id, **(env_kwargs or {}))
    space = env.observation_space
    if isinstance(space, gym.spaces.Dict) and "observation" in space.spaces and is_frame_space(space["observation"]):
        if image_size is not None:
            env.close()
            height, width = space["observation"].shape[:2]  # type: ignore[index]  # a frame space
            raise ValueError(
                f"image_size is for models trained on the state; the model of {env_id} sees its env's "
                f"{height}x{width} frames: leave it out"
            )
        venv = DummyVecEnv([lambda: env])
        venv.seed(seed)
        frames = _latent_agent_frames(venv, model_path, algo, seed, vae_path)
    else:
        frames = _state_agent_frames(env, env_id, model_path, algo, seed, 48 if image_size is None else int(image_size))
    episodes: list[dict[str, Any]] = []
    last_frames: list[np.ndarray] = []
    length = 0
    try:
        with FrameWriter(out_path, fps=fps) as writer:
            for observation, goal, metrics in frames:
                frame = side_by_side(observation, goal, scale)
                writer.write(frame)
                if metrics is None:
                    length += 1  # a step follows every frame but an episode's last
                    continue
                last_frames.append(frame)
                episodes.append({"length": length, **metrics})
                length = 0
                if len(episodes) == n_episodes:
                    break
            result = {
                "path": writer.path,
                "kind": writer.kind,
                "n_frames": writer.n_frames,
                "episodes": episodes,
                "last_frames": last_frames,
            }
    finally:
        frames.close()
    return result


def save_last_frames(frames: list[np.ndarray], titles: list[str], path: str, columns: int = 5) -> None:
    """A PNG of episodes' last frames (observation beside goal, as :func:`record_video` returns them),
    ``columns`` per row, each titled (e.g. with the episode's final metric).

    :param frames: HWC uint8 frames
    :param titles: one title per frame
    :param path: the PNG to write
    :param columns: frames per row
    """
    if not frames or len(frames) != len(titles):
        raise ValueError(f"save_last_frames needs one title per frame, got {len(frames)} frames and {len(titles)} titles")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = max(1, min(int(columns), len(frames)))
    rows = -(-len(frames) // cols)
    h, w = frames[0].shape[:2]
    # About one screen pixel per frame pixel at 100 dpi, with room for the titles.
    fig, axes = plt.subplots(rows, cols, figsize=(cols * w / 100 * 1.05, rows * (h / 100 + 0.3)), squeeze=False)
    panels = list(axes.flat)
    for ax in panels:
        ax.axis("off")
    for ax, frame, title in zip(panels[: len(frames)], frames, titles, strict=True):
        ax.imshow(frame)
        ax.set_title(title, fontsize=8)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
