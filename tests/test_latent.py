"""RIG / RIG + Skew-Fit from pixels: LatentGoalVecEnv, the latent buffer, the conv VAE callback."""

import os

import numpy as np
import pytest
import torch as th
from cli_helpers import run_cli, tiny_pixel_args
from stable_baselines3 import SAC, TD3
from stable_baselines3.common.env_util import make_vec_env

import sb3_skewfit.envs  # noqa: F401
from sb3_skewfit.buffers import LatentSkewFitReplayBuffer
from sb3_skewfit.callbacks import GoalEvalCallback, VAETrainingCallback, build_density_model
from sb3_skewfit.vae import ConvVAE, save_vae
from sb3_skewfit.vec_env import LatentGoalVecEnv
from sb3_skewfit.vec_env.latent_goal import latent_distance_reward

ENV_ID = "SkewFit/VisualDoor-v0"
EP_LEN = 100  # Table 3 path length of the door


@pytest.fixture(autouse=True)
def _private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SB3_SKEWFIT_CACHE", str(tmp_path / "cache"))


def make_latent_env(n_envs=2, latent_dim=4, source="skewed", env_kwargs=None, seed=0):
    venv = make_vec_env(ENV_ID, n_envs=n_envs, seed=seed, env_kwargs=env_kwargs)
    return LatentGoalVecEnv(venv, latent_dim=latent_dim, source=source, seed=seed)


def make_buffer(venv, size=1000, **kwargs):
    return LatentSkewFitReplayBuffer(size, venv.observation_space, venv.action_space, env=venv, n_envs=venv.num_envs, **kwargs)


def collect(venv, buffer, n_steps, seed=0):
    """Random actions stored as SB3's off-policy loop stores them (terminal observation at ends);
    ``buffer`` may be a list of buffers, which then all get the same transitions."""
    buffers = buffer if isinstance(buffer, (list, tuple)) else [buffer]
    rng = np.random.default_rng(seed)
    obs = venv.reset()
    for _ in range(n_steps):
        actions = rng.uniform(-1, 1, size=(venv.num_envs, *venv.action_space.shape)).astype(np.float32)
        next_obs, rewards, dones, infos = venv.step(actions)
        stored_next = {k: v.copy() for k, v in next_obs.items()}
        for i in np.flatnonzero(dones):
            for k in stored_next:
                stored_next[k][i] = infos[i]["terminal_observation"][k]
        for b in buffers:
            b.add(obs, stored_next, actions, rewards, dones, infos)
        obs = next_obs
    return obs


def assert_latents_equal(a, b, err_msg=""):
    # Equal up to float32 rounding: a conv batch of another size may round differently.
    np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6, err_msg=err_msg)


def nearest_distance(rows, candidates):
    """Distance from each row to the nearest candidate row."""
    return np.sqrt(((rows[:, None, :] - candidates[None, :, :]) ** 2).sum(-1)).min(axis=1)


def perturb(vae, seed=1):
    gen = th.Generator().manual_seed(seed)
    with th.no_grad():
        for p in vae.parameters():
            p.add_(0.05 * th.randn(p.shape, generator=gen))


def stored_latents_and_encodings(buffer, vae):
    b, e = buffer.live_slots()
    f = buffer.frames
    stored = {
        "obs": buffer.observations["observation"][b, e],
        "obs_achieved": buffer.observations["achieved_goal"][b, e],
        "next": buffer.next_observations["observation"][b, e],
        "next_achieved": buffer.next_observations["achieved_goal"][b, e],
        "goal": buffer.observations["desired_goal"][b, e],
        "next_goal": buffer.next_observations["desired_goal"][b, e],
    }
    enc = {
        "obs": f.get("observation", b, e),
        "next": f.get("observation", b, e, next_obs=True),
        "goal": f.get("desired_goal", b, e),
    }
    enc = {k: vae.encode_mean(v).numpy() for k, v in enc.items()}
    enc["obs_achieved"], enc["next_achieved"], enc["next_goal"] = enc["obs"], enc["next"], enc["goal"]
    return stored, enc


def test_observation_space_is_latent_and_step_encodes_frames():
    venv = make_latent_env(n_envs=2, latent_dim=4)
    for key in ("observation", "achieved_goal", "desired_goal"):
        space = venv.observation_space[key]
        assert space.shape == (4,) and space.dtype == np.float32 and np.isinf(space.low).all()
    obs = venv.reset()
    assert_latents_equal(obs["observation"], venv.encode(venv.frames))
    seen_done = False
    for _ in range(EP_LEN):
        prev_frames = venv.frames
        obs, rewards, dones, infos = venv.step(np.zeros((2, 3), dtype=np.float32))
        achieved, desired = obs["achieved_goal"].copy(), obs["desired_goal"].copy()
        for i, info in enumerate(infos):
            frames = info["frames"]
            np.testing.assert_array_equal(frames["obs"], prev_frames[i])
            if dones[i]:
                seen_done = True
                terminal = info["terminal_observation"]
                assert_latents_equal(terminal["observation"], venv.encode(frames["next"][None])[0])
                # Scored against the goal of the episode that ended.
                achieved[i], desired[i] = terminal["achieved_goal"], terminal["desired_goal"]
            else:
                np.testing.assert_array_equal(frames["next"], venv.frames[i])
        np.testing.assert_allclose(rewards, latent_distance_reward(achieved, desired), rtol=1e-6)
    assert seen_done


def test_eval_env_keeps_env_goal_images():
    # No sampler attached: the env's own (presampled) goal images, encoded.
    venv = make_latent_env(n_envs=1, source="skewed", env_kwargs=dict(eval_goals=True, n_eval_goals=5))
    obs = venv.reset()
    goal_image = venv.venv.get_attr("goal_image")[0]
    np.testing.assert_array_equal(venv.goal_frames[0], goal_image)
    assert_latents_equal(obs["desired_goal"][0], venv.encode(goal_image[None])[0])
    assert venv.venv.get_attr("goal_index")[0] >= 0 and venv.n_exploration_goals == 0
    for _ in range(EP_LEN):
        obs, _, dones, _ = venv.step(np.zeros((1, 3), dtype=np.float32))
    assert dones[0]
    np.testing.assert_array_equal(venv.goal_frames[0], venv.venv.get_attr("goal_image")[0])
    assert_latents_equal(obs["desired_goal"][0], venv.encode(venv.goal_frames)[0])


def test_refresh_reencodes_all_frames_and_rewards_follow_current_latents():
    th.manual_seed(0)
    venv = make_latent_env(n_envs=2)
    buffer = make_buffer(
        venv,
        rollout_goal_fraction=0.25,
        future_goal_fraction=0.25,
        skewed_goal_fraction=0.25,
        prior_goal_fraction=0.25,
        alpha=-1.0,
        n_importance_samples=2,
        refresh_chunk_size=64,
    )
    collect(venv, buffer, 130)  # one complete episode per env and one in progress
    stored, enc = stored_latents_and_encodings(buffer, venv.vae)
    for key in stored:
        assert_latents_equal(stored[key], enc[key], err_msg=key)  # encoded at step time
    perturb(venv.vae)  # a VAE update
    stale, enc = stored_latents_and_encodings(buffer, venv.vae)
    assert not np.allclose(stale["next"], enc["next"])
    stats = buffer.refresh(venv.vae)
    stored, enc = stored_latents_and_encodings(buffer, venv.vae)
    for key in stored:
        assert_latents_equal(stored[key], enc[key], err_msg=key)
    assert buffer.live_slots()[0].size == 260 and stats["n_states"] == 200  # in-progress episodes re-encoded too
    assert stats["n_frames_encoded"] < 1.1 * 260  # each distinct frame once
    assert np.isfinite(buffer.log_density[buffer.ep_length > 0]).all()

    s = buffer.sample(512)
    z_next, z_goal = s.next_observations["achieved_goal"].numpy(), s.observations["desired_goal"].numpy()
    np.testing.assert_allclose(s.rewards.numpy().ravel(), -np.linalg.norm(z_next - z_goal, axis=1), rtol=1e-5, atol=1e-6)
    # Every sampled latent is a current encoding of a stored frame (none is stale).
    current = np.unique(np.concatenate([enc["obs"], enc["next"]]), axis=0)
    stale_rows = np.unique(stale["next"], axis=0)
    for rows in (z_next, s.observations["observation"].numpy()):
        assert nearest_distance(rows, current).max() < 1e-5
        assert nearest_distance(rows, stale_rows).min() > 1e-4
    # Layout [rollout | future | skewed | prior]: the last quarter are z ~ N(0, I) latents.
    prior = z_goal[-128:]
    assert prior.shape == (128, 4) and abs(prior.mean()) < 0.2 and 0.8 < prior.std() < 1.2
    assert nearest_distance(z_goal[:128], np.unique(enc["goal"], axis=0)).max() < 1e-5  # rollout goals
    assert nearest_distance(z_goal[128:384], current).max() < 1e-5  # future and p_skewed goals


def test_refresh_precision_reaches_the_vae_and_stays_close():
    """log_prob_precision is passed to the VAE; bfloat16 log q stays within the Monte-Carlo noise."""
    venv = make_latent_env(n_envs=1)
    buffers = {
        p: make_buffer(venv, alpha=-1.0, n_importance_samples=4, log_prob_precision=p, seed=0) for p in ("float32", "bfloat16")
    }
    collect(venv, list(buffers.values()), EP_LEN + 5)
    seen = []
    original = venv.vae.log_prob
    venv.vae.log_prob = lambda *a, **kw: seen.append(kw.get("precision", "float32")) or original(*a, **kw)
    log_q = {}
    for precision, b in buffers.items():
        th.manual_seed(1)  # the same latents for both
        b.refresh(venv.vae)
        log_q[precision] = b.log_density[b.ep_length > 0]
    assert seen[0] == "float32" and seen[-1] == "bfloat16"
    assert np.isfinite(log_q["bfloat16"]).all() and not np.array_equal(log_q["bfloat16"], log_q["float32"])
    assert np.abs(log_q["bfloat16"] - log_q["float32"]).mean() < 0.5
    with pytest.raises(ValueError, match=r"log_prob_precision must be one of \('float32', 'bfloat16', 'auto'\)"):
        make_buffer(venv, log_prob_precision="half")


def test_hazan_reward_adds_minus_log_density():
    venv = make_latent_env(n_envs=1)
    kwargs = dict(
        rollout_goal_fraction=1.0,
        future_goal_fraction=0.0,
        skewed_goal_fraction=0.0,
        alpha=0.0,
        n_importance_samples=2,
        seed=0,
    )
    plain, hazan = make_buffer(venv, **kwargs), make_buffer(venv, hazan_lambda=0.1, **kwargs)
    collect(venv, [plain, hazan], EP_LEN + 20)
    plain.refresh(venv.vae)
    hazan.refresh(venv.vae)
    # RIG without Hazan: nothing reads log q, so it is not estimated.
    assert np.isnan(plain.log_density).all() and np.isfinite(hazan.log_density[hazan.ep_length > 0]).all()
    np.random.seed(3)
    a = plain.sample(64)
    np.random.seed(3)
    b = hazan.sample(64)
    np.random.seed(3)
    idx = np.random.choice(hazan.valid_slots(), size=64, replace=True)
    log_q = hazan.log_density.reshape(-1)[idx]
    np.testing.assert_allclose(b.rewards.numpy().ravel(), a.rewards.numpy().ravel() - 0.1 * log_q, rtol=1e-5)


def test_exploration_goals_are_latents_of_stored_frames_or_prior():
    venv = make_latent_env(n_envs=2, source="skewed")
    buffer = make_buffer(venv, alpha=-1.0, n_importance_samples=2)
    venv.attach(buffer)
    obs = venv.reset()  # empty buffer: prior goals, frame = decoded z
    np.testing.assert_array_equal(venv.goal_frames, venv.decode(obs["desired_goal"]))
    collect(venv, buffer, EP_LEN + 5)
    buffer.refresh(venv.vae)
    obs = venv.reset()
    n_before = venv.n_exploration_goals
    stored = buffer.frames.get("observation", *buffer.live_slots(), next_obs=True).reshape(-1, 48 * 48 * 3)
    for i in range(2):
        assert (stored == venv.goal_frames[i].reshape(1, -1)).all(axis=1).any()  # a stored state s_g
    assert_latents_equal(obs["desired_goal"], venv.encode(venv.goal_frames))  # z_g = q_phi(s_g)
    assert n_before >= 4
    # Prior goals (RIG): z ~ N(0, I) with the decoded frame; after a VAE update they are re-encoded.
    prior_env = make_latent_env(n_envs=2, source="prior")
    prior_env.attach(buffer)
    obs = prior_env.reset()
    np.testing.assert_array_equal(prior_env.goal_frames, prior_env.decode(obs["desired_goal"]))
    perturb(prior_env.vae)
    fresh = prior_env.reencode()
    assert_latents_equal(fresh["desired_goal"], prior_env.encode(prior_env.goal_frames))
    assert_latents_equal(fresh["observation"], prior_env.encode(prior_env.frames))


def test_fitted_prior_goals_follow_the_encodings():
    # Alg. 2 l. 3 / the 2019 code's dist_mu, dist_std: prior goals from a Gaussian fitted to the encodings.
    venv = make_latent_env(n_envs=2, source="prior")
    standard = make_buffer(venv, alpha=0.0)
    fitted = make_buffer(venv, alpha=0.0, prior_goal_distribution="fitted", seed=0)
    collect(venv, [standard, fitted], EP_LEN + 5)
    for b in (standard, fitted):
        b.refresh(venv.vae)
    z = fitted.next_observations["achieved_goal"][fitted.live_slots()]
    np.testing.assert_allclose(fitted.latent_mean, z.mean(0), rtol=1e-4, atol=1e-5)
    goals = fitted.sample_prior_goals(20_000)
    np.testing.assert_allclose(goals.mean(0), z.mean(0), atol=4 * z.std(0).max() / np.sqrt(20_000) + 1e-4)
    np.testing.assert_allclose(goals.std(0), z.std(0), rtol=0.05, atol=1e-4)
    assert abs(standard.sample_prior_goals(20_000).std(0).mean() - 1.0) < 0.05
    # The diagnostic sees it: fitted prior goals sit much closer to the encodings than N(0, I) ones.
    assert fitted.latent_diagnostics()["prior_goal_distance"] < standard.latent_diagnostics()["prior_goal_distance"]
    # The prior exploration goals of the wrapper come from the attached buffer's prior.
    venv.attach(fitted)
    obs = venv.reset()
    np.testing.assert_array_equal(venv.goal_frames, venv.decode(obs["desired_goal"]))
    with pytest.raises(ValueError, match="prior_goal_distribution"):
        make_buffer(venv, prior_goal_distribution="buffer")


@pytest.mark.parametrize("source", ["skewed", "prior"])
def test_first_episode_gets_an_exploration_goal(source):
    """learn() resets before the callback attaches the buffer: the first episode's goal is still
    an exploration goal (the prior while the buffer is empty), not the env's goal image."""
    venv = make_latent_env(n_envs=2, latent_dim=4, source=source)
    model = SAC(
        "MultiInputPolicy",
        venv,
        replay_buffer_class=LatentSkewFitReplayBuffer,
        replay_buffer_kwargs=dict(alpha=-0.5, n_importance_samples=2),
        learning_starts=1000,
        buffer_size=500,
        policy_kwargs=dict(net_arch=[8]),
        seed=0,
    )
    env_goal_images = np.stack(venv.venv.get_attr("goal_image"))
    model.learn(10, callback=tiny_callback())
    assert venv.n_exploration_goals == 2 and venv.steps_since_reset == 5
    np.testing.assert_array_equal(venv.goal_frames, venv.decode(venv.goals))  # decoded z ~ N(0, I)
    assert not np.array_equal(venv.goal_frames, env_goal_images)
    stored = model.replay_buffer.frames.get("desired_goal", np.zeros(2, dtype=int), np.arange(2))
    np.testing.assert_array_equal(stored, venv.goal_frames)  # the transitions were collected with them
    assert_latents_equal(model._last_obs["desired_goal"], venv.goals)
    # Later in an episode nothing is swapped.
    assert venv.restart_goals() is None


@pytest.mark.parametrize("wrapping", ["subproc", "vecnormalize"])
def test_latent_mode_under_subproc_and_vecnormalize(wrapping):
    """Frames from SubprocVecEnv workers (forkserver) reach the buffer; under VecNormalize the
    buffer keeps raw latents (rewards from them) and the policy sees normalised ones."""
    from stable_baselines3.common.vec_env import SubprocVecEnv, VecNormalize

    if wrapping == "subproc":
        # "module:id": a forkserver worker imports the registration itself (the CLI's workers
        # get it from the preloaded __main__, sb3_skewfit.cli).
        images = make_vec_env(
            f"sb3_skewfit.envs:{ENV_ID}",
            n_envs=2,
            seed=0,
            vec_env_cls=SubprocVecEnv,
            vec_env_kwargs=dict(start_method="forkserver"),
        )
    else:
        images = make_vec_env(ENV_ID, n_envs=1, seed=0)
    latent_env = LatentGoalVecEnv(images, latent_dim=4, source="skewed", seed=0)
    env = VecNormalize(latent_env, norm_reward=False) if wrapping == "vecnormalize" else latent_env
    n_envs = env.num_envs
    callback = VAETrainingCallback(
        schedule=[{"until": None, "every": 100, "batches": 2}], batch_size=16, start_step=EP_LEN * n_envs, model_class="conv"
    )
    model = SAC(
        "MultiInputPolicy",
        env,
        replay_buffer_class=LatentSkewFitReplayBuffer,
        replay_buffer_kwargs=dict(alpha=-0.5, n_importance_samples=2),
        learning_starts=EP_LEN * n_envs + 20,
        batch_size=32,
        buffer_size=2000,
        policy_kwargs=dict(net_arch=[16, 16]),
        seed=0,
    )
    try:
        model.learn(EP_LEN * n_envs + 120, callback=callback)
        buffer = model.replay_buffer
        assert buffer.n_refreshes >= 2 and latent_env.n_exploration_goals >= 2 * n_envs
        stored, enc = stored_latents_and_encodings(buffer, latent_env.vae)
        for key in stored:
            assert_latents_equal(stored[key], enc[key], err_msg=key)  # raw latents of the worker frames
        raw = buffer.sample(256)
        z_next, z_goal = raw.next_observations["achieved_goal"].numpy(), raw.observations["desired_goal"].numpy()
        np.testing.assert_allclose(raw.rewards.numpy().ravel(), -np.linalg.norm(z_next - z_goal, axis=1), rtol=1e-5, atol=1e-6)
        if wrapping == "vecnormalize":
            rng_state = buffer.rng.bit_generator.state  # p_skewed draws use the buffer's own generator
            np.random.seed(0)
            seen = buffer.sample(64, env=env).observations
            np.random.seed(0)
            buffer.rng.bit_generator.state = rng_state
            raw = {k: v.numpy() for k, v in buffer.sample(64).observations.items()}
            expected = env.normalize_obs(raw)
            for key in raw:
                np.testing.assert_allclose(seen[key].numpy(), expected[key], rtol=1e-5, atol=1e-5)
            assert not np.allclose(seen["observation"].numpy(), raw["observation"])
    finally:
        env.close()


def test_best_model_by_true_metric_with_its_vae(tmp_path):
    """best_model.zip is the evaluation with the lowest final angle difference, saved with the
    VAE of that moment (best_model_vae.pt), not the run's last VAE."""
    from sb3_skewfit.vae import load_vae

    venv = make_latent_env(n_envs=1, latent_dim=4, source="skewed")
    eval_env = make_latent_env(n_envs=1, latent_dim=4, env_kwargs=dict(eval_goals=True, n_eval_goals=3), seed=1)
    model = SAC(
        "MultiInputPolicy",
        venv,
        replay_buffer_class=LatentSkewFitReplayBuffer,
        replay_buffer_kwargs=dict(alpha=-0.5, n_importance_samples=2),
        learning_starts=150,
        batch_size=32,
        buffer_size=2000,
        policy_kwargs=dict(net_arch=[16, 16]),
        seed=0,
    )
    evaluation = GoalEvalCallback(
        eval_env, eval_freq=100, n_eval_episodes=2, log_path=str(tmp_path), best_model_save_path=str(tmp_path), verbose=0
    )
    model.learn(500, callback=[tiny_callback(), evaluation])
    data = np.load(tmp_path / "evaluations.npz")
    per_eval = data["final_angle_difference"].mean(axis=1)
    best = int(np.argmin(per_eval))  # the first of equal minima: only strict improvements save
    assert evaluation.best_metric_value == pytest.approx(per_eval[best])
    assert (tmp_path / "best_model.zip").is_file()
    _, checkpoint = load_vae(tmp_path / "best_model_vae.pt")
    assert checkpoint["extra"]["num_timesteps"] == data["timesteps"][best]
    assert SAC.load(tmp_path / "best_model.zip", env=venv).observation_space == venv.observation_space


def tiny_callback(**kwargs):
    return VAETrainingCallback(
        schedule=[{"until": 200, "every": 100, "batches": 3, "skew": False}, {"until": None, "every": 100, "batches": 3}],
        batch_size=16,
        start_step=100,
        model_class="conv",
        **kwargs,
    )


@pytest.mark.parametrize("algo", [SAC, TD3])
def test_short_run_trains_the_wrapper_vae(algo, tmp_path):
    th.manual_seed(0)
    venv = make_latent_env(n_envs=1, latent_dim=4, source="skewed")
    eval_env = make_latent_env(n_envs=1, latent_dim=4, env_kwargs=dict(eval_goals=True, n_eval_goals=3), seed=1)
    model = algo(
        "MultiInputPolicy",
        venv,
        replay_buffer_class=LatentSkewFitReplayBuffer,
        replay_buffer_kwargs=dict(alpha=-0.5, n_importance_samples=2),
        learning_starts=150,
        batch_size=32,
        buffer_size=2000,
        policy_kwargs=dict(net_arch=[16, 16]),
        seed=0,
        tensorboard_log=str(tmp_path / "tb") if algo is SAC else None,
    )
    callback = tiny_callback(save_path=str(tmp_path), log_images=4)
    evaluation = GoalEvalCallback(eval_env, eval_freq=300, n_eval_episodes=1, log_path=str(tmp_path))
    before = {k: v.clone() for k, v in venv.vae.state_dict().items()}
    n_steps = 300
    model.learn(n_steps, callback=[callback, evaluation])
    buffer = model.replay_buffer
    assert callback.vae is venv.vae and eval_env.vae is venv.vae  # one VAE, shared with evaluation
    assert not all(th.equal(before[k], v) for k, v in venv.vae.state_dict().items())
    assert [h["num_timesteps"] for h in callback.history] == list(range(100, n_steps + 1, 100))
    assert callback.history[-1]["vae/skewed_training"] == 1.0 and buffer.skew_active
    assert venv.n_exploration_goals >= n_steps // EP_LEN
    stored, enc = stored_latents_and_encodings(buffer, venv.vae)
    for key in stored:
        assert_latents_equal(stored[key], enc[key], err_msg=key)
    # The model's next observation was re-encoded with the trained VAE too.
    assert_latents_equal(model._last_obs["observation"], venv.encode(venv.frames))
    assert_latents_equal(model._last_obs["desired_goal"], venv.encode(venv.goal_frames))
    assert (tmp_path / "vae.pt").is_file()
    grids = callback.image_grids(4)  # App. B.3 / Fig. 12 grids, 50 px per 48 px image
    assert grids["vae/reconstructions"].shape == (100, 200, 3) and grids["vae/prior_samples"].shape == (50, 200, 3)
    assert grids["goals/p_skewed_samples"].dtype == np.uint8
    # Is the latent space usable by a policy? Logged at every VAE update (latent/*).
    last = callback.history[-1]
    assert 0 <= last["latent/active_units"] <= 4 and last["latent/encoder_std_mean"] >= last["latent/encoder_std_min"] >= 0
    for key in ("latent/encoding_nn_distance", "latent/skewed_goal_distance", "latent/prior_goal_distance"):
        assert np.isfinite(last[key]) and last[key] >= 0
    # p_skewed goals are stored states: their nearest encoding is themselves.
    assert last["latent/skewed_goal_distance"] == pytest.approx(0.0, abs=1e-6)
    if algo is SAC:
        assert "angle_difference" in evaluation.last_metrics
        # The probe of latent distance against the true metric: one final latent distance per episode.
        assert len(evaluation._latent_distances) == 1 and evaluation._latent_distances[0] > 0
        data = np.load(tmp_path / "evaluations.npz")
        assert data["final_angle_difference"].shape == (1, 1)
        events = b"".join(p.read_bytes() for p in (tmp_path / "tb").rglob("events.out.tfevents.*"))
        for key in grids:
            assert key.encode() in events
        # The buffer pickles with its frames and latents (save_replay_buffer / load_replay_buffer).
        model.save_replay_buffer(tmp_path / "buffer.pkl")
        resumed_env = make_latent_env(n_envs=1, latent_dim=4, seed=2)
        resumed = SAC(
            "MultiInputPolicy",
            resumed_env,
            replay_buffer_class=LatentSkewFitReplayBuffer,
            replay_buffer_kwargs=dict(alpha=-0.5),
            learning_starts=10_000,
            buffer_size=2000,
            policy_kwargs=dict(net_arch=[16, 16]),
        )
        resumed.load_replay_buffer(tmp_path / "buffer.pkl")
        loaded = resumed.replay_buffer
        b, e = buffer.live_slots()
        for key in ("observation", "desired_goal"):
            np.testing.assert_array_equal(loaded.observations[key][b, e], buffer.observations[key][b, e])
            np.testing.assert_array_equal(loaded.frames.get(key, b, e), buffer.frames.get(key, b, e))
        # Resuming loads the saved VAE into the new env's wrapper and re-encodes its observation.
        resumed.learn(1, callback=tiny_callback(load_path=str(tmp_path / "vae.pt")), reset_num_timesteps=False)
        for a, c in zip(venv.vae.state_dict().values(), resumed_env.vae.state_dict().values(), strict=False):
            th.testing.assert_close(a, c)
        assert_latents_equal(resumed._last_obs["observation"], venv.encode(resumed_env.frames))


def test_bad_inputs_are_clear(tmp_path):
    with pytest.raises(ValueError, match="exploration goal source must be one of"):
        make_latent_env(n_envs=1, source="uniform")
    venv = make_latent_env(n_envs=1, latent_dim=4)
    with pytest.raises(ValueError, match="alpha must be a number <= 0"):
        make_buffer(venv, alpha=0.5)
    with pytest.raises(ValueError, match=r"needs the env wrapped in sb3_skewfit.vec_env.LatentGoalVecEnv"):
        raw = make_vec_env(ENV_ID, n_envs=1)
        LatentSkewFitReplayBuffer(10, venv.observation_space, venv.action_space, env=raw)
    with pytest.raises(ValueError, match="model_class 'conv' needs uint8 frames"):
        build_density_model(venv.observation_space["achieved_goal"], "conv")
    # A saved VAE whose latent size differs from the env's LatentGoalVecEnv.
    save_vae(tmp_path / "vae.pt", ConvVAE(latent_dim=8))
    model = SAC(
        "MultiInputPolicy",
        venv,
        replay_buffer_class=LatentSkewFitReplayBuffer,
        learning_starts=10,
        buffer_size=200,
        policy_kwargs=dict(net_arch=[8]),
    )
    with pytest.raises(
        ValueError, match=r"has latent_dim 8, beta 1.0, recon_reduction sum but the LatentGoalVecEnv has latent_dim 4"
    ):
        model.learn(1, callback=tiny_callback(load_path=str(tmp_path / "vae.pt")))


TABLE_3 = {  # path length is the registration's; latent size, beta, alpha, schedule, goal source
    # beta: Table 3's 20 / 20 / 30 scaled to 1 / 1 / 1.5 (the named deviation of the configs)
    "SkewFit/VisualPusher-v0": dict(latent_dim=4, beta=1.0, alpha=-1.0, schedule="c5_2", source="prior", hazan=0.1),
    "SkewFit/VisualDoor-v0": dict(latent_dim=16, beta=1.0, alpha=-0.5, schedule="c5_1", source="skewed", hazan=0.1),
    "SkewFit/VisualPickup-v0": dict(latent_dim=16, beta=1.5, alpha=-1.0, schedule="c5_2", source="skewed", hazan=0.01),
}


@pytest.mark.parametrize("algo", ["sac", "td3"])
def test_visual_configs_follow_tables_2_and_3(algo):
    from sb3_skewfit.zoo.config import config_dir, load_config

    entries = load_config(os.path.join(config_dir(), f"{algo}.yml"))  # td3.yml: sac.yml's entries
    assert "SkewFit/FourRooms-v0" in entries
    for env_id, table in TABLE_3.items():
        for variant in ("", "#rig", "#hazan"):
            entry = entries[env_id + variant]
            kwargs = entry["replay_buffer_kwargs"]
            wrapper = entry["vec_env_wrapper"][0]["sb3_skewfit.vec_env.LatentGoalVecEnv"]
            vae = entry["callback"][0]["sb3_skewfit.callbacks.VAETrainingCallback"]
            assert entry["replay_buffer_class"] == "LatentSkewFitReplayBuffer"
            assert (wrapper["latent_dim"], wrapper["beta"]) == (table["latent_dim"], table["beta"])
            assert entry["eval_env_kwargs"]["eval_goals"] is True and entry["gamma"] == 0.99
            assert entry["policy_kwargs"] == "dict(net_arch=[400, 300], optimizer_kwargs=dict(fused=True))"
            rig = "rig" in variant or variant == "#hazan"
            assert kwargs["alpha"] == (0.0 if rig else table["alpha"])
            source = "prior" if rig else table["source"]
            assert wrapper["source"] == source
            assert kwargs[f"{source}_goal_fraction"] == 0.5 and kwargs["future_goal_fraction"] == 0.3
            assert kwargs.get("hazan_lambda", 0.0) == (table["hazan"] if variant == "#hazan" else 0.0)
            assert kwargs["log_prob_precision"] == "auto"
            # Table 2, C.3
            assert (entry["batch_size"], entry["gradient_steps"], entry["buffer_size"]) == (1024, 2, 100_000)
            assert kwargs["n_importance_samples"] == 10 and entry["learning_starts"] == 10_000
            assert (vae["schedule"], vae["batch_size"], vae["start_step"]) == (table["schedule"], 64, 10_000)
    # The three above and their fitted-prior twins are all the visual entries: no smaller profile.
    fitted = {"rig-fitted": "#rig", "fitted": ""}
    variants = {key.partition("#")[2] for key in entries if key.startswith("SkewFit/Visual")}
    assert variants - set(fitted) == {"", "rig", "hazan"}
    for key, entry in entries.items():
        env_id, _, variant = key.partition("#")
        if env_id.startswith("SkewFit/Visual") and variant in fitted:
            # Alg. 2 l. 3's prior fitted to the encodings, and nothing else changed.
            base = entries[env_id + fitted[variant]]
            kwargs = dict(entry["replay_buffer_kwargs"])
            assert kwargs.pop("prior_goal_distribution") == "fitted" and kwargs == base["replay_buffer_kwargs"]
            assert {k: v for k, v in entry.items() if k != "replay_buffer_kwargs"} == {
                k: v for k, v in base.items() if k != "replay_buffer_kwargs"
            }


def test_cli_pixel_entry_produces_model_vae_and_eval_metrics(tmp_path):
    result = run_cli(
        [
            "train",
            "--algo",
            "sac",
            "--env",
            ENV_ID,
            "-n",
            "300",
            "-f",
            "logs",
            "--eval-freq",
            "300",
            "--eval-episodes",
            "2",
            *tiny_pixel_args(),
        ],
        tmp_path,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    run_dir = tmp_path / "logs" / "sac" / "SkewFit-VisualDoor-v0_1"
    assert (run_dir / "SkewFit-VisualDoor-v0.zip").is_file() and (run_dir / "vae.pt").is_file()
    data = np.load(run_dir / "evaluations.npz")
    assert data["final_angle_difference"].shape == (1, 2) and np.isfinite(data["final_angle_difference"]).all()
    # The logger prints "eval/" once, then its keys indented.
    assert "|    final_angle_difference" in result.stdout and "|    success_rate" in result.stdout
    config = (run_dir / "SkewFit-VisualDoor-v0" / "config.yml").read_text()
    assert "alpha: -0.5" in config and "LatentSkewFitReplayBuffer" in config
    # enjoy encodes with the VAE saved beside the model.
    result = run_cli(
        ["enjoy", "--algo", "sac", "--env", ENV_ID, "-f", "logs", "--no-render", "-n", "110", "--num-threads", "1"], tmp_path
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert "Success rate" in result.stdout


@pytest.mark.parametrize(
    "params, message",
    [
        ("vec_env_wrapper:[{'sb3_skewfit.vec_env.LatentGoalVecEnv': dict(source='uniform')}]", "exploration goal source"),
        ("replay_buffer_kwargs:dict(alpha=0.5)", "alpha must be a number <= 0"),
    ],
)
def test_cli_bad_config_is_one_line(params, message, tmp_path):
    result = run_cli(
        ["train", "--env", ENV_ID, "-n", "10", "--eval-freq", "-1", "-params", "buffer_size:1000", params], tmp_path
    )
    assert result.returncode == 2, result.stderr[-2000:]
    assert message in result.stderr and "Traceback" not in result.stderr
    assert len([line for line in result.stderr.splitlines() if "error" in line]) == 1


def test_guide_pixel_example_runs():
    import re
    from pathlib import Path

    # The pixel example of the user guide (docs/guide/pixels.md), as a reader copies it.
    text = (Path(__file__).resolve().parents[1] / "docs" / "guide" / "pixels.md").read_text()
    block = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    code = block
    # Same code, a budget that fits a unit test.
    for old, new in [
        ("model.learn(100_000", "model.learn(250"),
        ("buffer_size=100_000, batch_size=1024, gradient_steps=2", "buffer_size=1000, batch_size=16, gradient_steps=1"),
        (
            "learning_starts=10_000, policy_kwargs=dict(net_arch=[400, 300])",
            "learning_starts=120, policy_kwargs=dict(net_arch=[8])",
        ),
        ('schedule="c5_1", start_step=10_000', "schedule=[dict(until=None, every=100, batches=2)], start_step=100"),
        ("eval_freq=5000, n_eval_episodes=20", "eval_freq=250, n_eval_episodes=1"),
        ("env_kwargs=dict(eval_goals=True)", "env_kwargs=dict(eval_goals=True, n_eval_goals=2)"),
    ]:
        assert old in code, old
        code = code.replace(old, new)
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)
    model = namespace["model"]
    assert model.num_timesteps == 250 and model.replay_buffer.n_refreshes == 2
    assert namespace["eval_env"].vae is namespace["env"].vae
