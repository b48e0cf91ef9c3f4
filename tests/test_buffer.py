import numpy as np
import pytest
import torch as th
from sb3_contrib import TQC
from stable_baselines3 import SAC, TD3, HerReplayBuffer
from stable_baselines3.common.envs import BitFlippingEnv
from stable_baselines3.common.vec_env import DummyVecEnv
from stable_baselines3.her.goal_selection_strategy import GoalSelectionStrategy

from sb3_skewfit.buffers import SkewFitReplayBuffer
from sb3_skewfit.buffers.density_model import draw_density_candidates, impute_log_density
from sb3_skewfit.skew import skew_weights


class QuadraticDensity:
    """A stand-in density model with a known log q(x) = -scale * ||x||^2 (and a fixed prior sample)."""

    def __init__(self, input_shape, scale=1.0, prior_value=1.0):
        self.input_shape = tuple(input_shape)
        self.scale = scale
        self.prior_value = prior_value

    def log_prob(self, x, n_samples=10, estimator="iwae"):
        x = th.as_tensor(np.asarray(x, dtype=np.float32))
        return -self.scale * (x**2).reshape(len(x), -1).sum(-1)

    def sample(self, n, noise=True):
        return th.full((n, *self.input_shape), self.prior_value)


N_BITS = 4
EP_LEN = 5


def sir_probabilities(sir):
    """The categorical distribution a SIRSampler draws from (uniform without weights)."""
    if sir.cdf is None:
        return np.full(sir.items.size, 1.0 / sir.items.size)
    return np.diff(sir.cdf, prepend=0.0)


def make_venv(n_envs=1):
    return DummyVecEnv([lambda: BitFlippingEnv(n_bits=N_BITS, continuous=True, max_steps=EP_LEN)] * n_envs)


def make_buffer(cls=SkewFitReplayBuffer, size=200, n_envs=1, venv=None, **kwargs):
    venv = venv or make_venv(n_envs)
    return cls(size, venv.observation_space, venv.action_space, env=venv, n_envs=n_envs, **kwargs), venv


def fill(buffers, venv, n_steps, seed=0, start_obs=None):
    """Roll out random actions in ``venv`` and add the same transitions to every buffer."""
    rng = np.random.default_rng(seed)
    venv.seed(seed)
    obs = venv.reset() if start_obs is None else start_obs
    for _ in range(n_steps):
        actions = rng.uniform(-1, 1, size=(venv.num_envs, N_BITS)).astype(np.float32)
        next_obs, rewards, dones, infos = venv.step(actions)
        real_next = {k: v.copy() for k, v in next_obs.items()}
        for i, done in enumerate(dones):
            if done:
                for k in real_next:
                    real_next[k][i] = infos[i]["terminal_observation"][k]
        for b in buffers:
            b.add(obs, real_next, actions, rewards, dones, infos)
        obs = next_obs
    return obs


def test_drop_in_equivalent_to_her_with_skew_fractions_zero():
    her, venv = make_buffer(HerReplayBuffer, n_sampled_goal=4)
    skew, _ = make_buffer(
        venv=venv, rollout_goal_fraction=0.2, future_goal_fraction=0.8, skewed_goal_fraction=0.0, prior_goal_fraction=0.0
    )
    fill([her, skew], venv, 120)
    for seed in range(3):
        np.random.seed(seed)
        a = her.sample(64)
        np.random.seed(seed)
        b = skew.sample(64)
        for key in a.observations:
            th.testing.assert_close(a.observations[key], b.observations[key])
            th.testing.assert_close(a.next_observations[key], b.next_observations[key])
        th.testing.assert_close(a.actions, b.actions)
        th.testing.assert_close(a.rewards, b.rewards)
        th.testing.assert_close(a.dones, b.dones)


@pytest.mark.parametrize("n_envs", [1, 2])
def test_rewards_consistent_with_goals(n_envs):
    buf, venv = make_buffer(
        n_envs=n_envs,
        rollout_goal_fraction=0.25,
        future_goal_fraction=0.25,
        skewed_goal_fraction=0.25,
        prior_goal_fraction=0.25,
    )
    fill([buf], venv, 60)
    buf.refresh(QuadraticDensity((N_BITS,)))
    s = buf.sample(256)
    env = BitFlippingEnv(n_bits=N_BITS, continuous=True)
    expected = env.compute_reward(
        s.next_observations["achieved_goal"].numpy(), s.observations["desired_goal"].numpy(), [{}] * 256
    )
    np.testing.assert_allclose(s.rewards.numpy().ravel(), expected)
    th.testing.assert_close(s.observations["desired_goal"], s.next_observations["desired_goal"])
    # The last quarter are prior goals: the model's sample value.
    assert th.all(s.observations["desired_goal"][-64:] == 1)


def test_refresh_matches_model_and_skews_sir():
    buf, venv = make_buffer(alpha=-1.0, seed=0)
    fill([buf], venv, 100)
    model = QuadraticDensity((N_BITS,), scale=1.0)
    stats = buf.refresh(model)
    valid = buf.valid_slots()
    b, e = np.unravel_index(valid, buf.ep_length.shape)
    ag = buf.next_observations["achieved_goal"][b, e]
    np.testing.assert_allclose(buf.log_density[b, e], -(ag**2).sum(-1))
    w = skew_weights(-(ag**2).sum(-1), -1.0)
    assert stats["ess"] == pytest.approx(1 / np.square(w).sum())
    # SIR slot frequencies follow q^alpha exactly (in expectation).
    sb, se = buf.sample_skewed_slots(200_000)
    freq = np.bincount(np.ravel_multi_index((sb, se), buf.ep_length.shape), minlength=buf.ep_length.size)[valid] / 200_000
    np.testing.assert_allclose(freq, w, atol=0.004)
    # alpha = -1 favours low-density (many ones) achieved goals over uniform sampling.
    skewed_goals = buf.sample_skewed_goals(20_000)
    assert (skewed_goals**2).sum(-1).mean() > (ag**2).sum(-1).mean() + 0.1


def test_density_candidates_build_p_skewed_by_sir_over_a_uniform_draw():
    full, venv = make_buffer(alpha=-1.0, seed=0, size=1000)
    some, _ = make_buffer(alpha=-1.0, seed=0, size=1000, venv=venv, density_candidates=300)
    every, _ = make_buffer(alpha=-1.0, seed=0, size=1000, venv=venv, density_candidates=10_000)
    fill([full, some, every], venv, 800)
    model = QuadraticDensity((N_BITS,))
    reference = full.refresh(model)
    # M above the buffer's size: exactly the full refresh.
    assert every.refresh(model) == reference
    np.testing.assert_array_equal(every.log_density, full.log_density)
    stats = some.refresh(model)
    assert stats["n_density_candidates"] == 300 and stats["n_states"] == reference["n_states"] == 800
    estimated = np.isfinite(some.log_density)
    assert estimated.sum() == 300
    # SIR over the candidates: only they are drawn, with frequencies q^alpha renormalised over them.
    valid = some.valid_slots()
    candidates = valid[estimated.reshape(-1)[valid]]
    draws = np.ravel_multi_index(some.sample_skewed_slots(300_000), some.ep_length.shape)
    assert set(np.unique(draws)) <= set(candidates)
    w = skew_weights(some.log_density.reshape(-1)[candidates], -1.0)
    freq = np.bincount(draws, minlength=some.ep_length.size)[candidates] / draws.size
    np.testing.assert_allclose(freq, w, atol=0.003)
    # The others keep their last estimate: a second refresh draws new candidates, the old stay.
    first = some.log_density.copy()
    second = some.refresh(QuadraticDensity((N_BITS,), scale=2.0))
    kept = np.isfinite(first) & ~np.isclose(some.log_density, 2.0 * first)
    np.testing.assert_array_equal(some.log_density[kept], first[kept])
    assert 0 < second["refresh_change_slots"] < 300  # the slots drawn both times

    # Consistent: the goals drawn are distributed over states as the full refresh's (bits set).
    def ones_histogram(buffer):
        goals = buffer.sample_skewed_goals(200_000)
        return np.bincount((goals > 0.5).sum(-1), minlength=N_BITS + 1) / len(goals)

    some.refresh(model)
    full_hist, some_hist = ones_histogram(full), ones_histogram(some)
    assert 0.5 * np.abs(full_hist - some_hist).sum() < 0.05
    assert stats["ess_fraction"] == pytest.approx(reference["ess_fraction"], rel=0.15)
    with pytest.raises(ValueError, match="density_candidates must be None"):
        make_buffer(density_candidates=1)


def record_candidate_draws(monkeypatch) -> list[np.ndarray]:
    """The positions each refresh of a buffer draws as its candidates, in order."""
    import sb3_skewfit.buffers.skewfit_replay_buffer as module

    drawn: list[np.ndarray] = []
    draw = module.draw_density_candidates
    monkeypatch.setattr(module, "draw_density_candidates", lambda *a: drawn.append(draw(*a)) or drawn[-1])
    return drawn


def test_density_neighbors_impute_the_other_states_log_q_from_their_nearest_candidates(monkeypatch):
    full, venv = make_buffer(alpha=-1.0, seed=0, size=1000)
    some, _ = make_buffer(alpha=-1.0, seed=0, size=1000, venv=venv, density_candidates=300, density_neighbors=3)
    fill([full, some], venv, 800)
    model = QuadraticDensity((N_BITS,))
    full.refresh(model)
    drawn = record_candidate_draws(monkeypatch)  # the positions the refresh will draw
    stats = some.refresh(model)
    valid = some.valid_slots()
    b, e = np.unravel_index(valid, some.ep_length.shape)
    assert stats["n_density_candidates"] == 300 and np.isfinite(some.log_density[b, e]).all()
    # The candidates keep their estimate; every other state the mean of its 3 nearest candidates' (brute force).
    points = some._stored("achieved_goal", b, e, next_obs=True)
    log_q = some.log_density[b, e]
    table = drawn[0]
    np.testing.assert_array_equal(log_q[table], full.log_density[b, e][table])
    rest = np.setdiff1d(np.arange(valid.size), table)
    d = ((points[rest, None, :] - points[None, table, :]) ** 2).sum(-1)
    nearest = np.sort(d, axis=1)[:, :3]
    # Ties at the third distance may pick either neighbour: compare where the 3rd and 4th differ.
    clear = np.sort(d, axis=1)[:, 3] > nearest[:, 2] + 1e-9
    expected = full.log_density[b, e][table][np.argsort(d, axis=1, kind="stable")[:, :3]].mean(1)
    np.testing.assert_allclose(log_q[rest][clear], expected[clear], rtol=1e-6)
    # p_skewed by SIR over every stored state (q^alpha of the imputed log q), not over the candidates alone.
    draws = np.ravel_multi_index(some.sample_skewed_slots(300_000), some.ep_length.shape)
    assert np.isin(draws, valid[rest]).mean() > 0.5
    freq = np.bincount(draws, minlength=some.ep_length.size)[valid] / draws.size
    np.testing.assert_allclose(freq, skew_weights(log_q, -1.0), atol=0.003)
    assert stats["ess_fraction"] == pytest.approx(stats["ess"] / valid.size)
    # Without candidates (or with M above the buffer) there is nothing to impute: the full refresh.
    every, _ = make_buffer(alpha=-1.0, seed=0, size=1000, venv=venv, density_candidates=10_000, density_neighbors=3)
    fill([every], venv, 800)
    every.refresh(model)
    np.testing.assert_array_equal(every.log_density, full.log_density)
    with pytest.raises(ValueError, match="density_neighbors must be None"):
        make_buffer(density_neighbors=0)


def test_density_candidate_skew_draws_candidates_from_the_mixture_of_uniform_and_the_last_p_skewed():
    """Successive sampling without replacement from (1 - f) / n + f * w: exact exclusion
    probabilities for n = 3 slots and M = 2 candidates; a slot without an estimate has only the
    uniform part; uniform without an estimate anywhere or with f = 0."""
    rng = np.random.default_rng(0)
    previous = np.log(np.array([0.5, 0.3, 0.2]))  # q; w = q^-1 normalised
    w = skew_weights(previous, -1.0)
    p = 0.5 / 3 + 0.5 * w

    def exclusion(p: np.ndarray) -> np.ndarray:
        """P(slot i is not among the 2 drawn) = P(the other two are drawn, in either order)."""
        out = np.empty(3)
        for i in range(3):
            j, k = (x for x in range(3) if x != i)
            out[i] = p[j] * p[k] / (1 - p[j]) + p[k] * p[j] / (1 - p[k])
        return out

    def excluded(previous: np.ndarray, skew: float = 0.5, n: int = 6_000) -> np.ndarray:
        counts = np.zeros(3)
        for _ in range(n):
            drawn = draw_density_candidates(rng, previous, 2, skew, -1.0, None)
            assert drawn.size == 2 and np.all(np.diff(drawn) > 0)
            counts[np.setdiff1d(np.arange(3), drawn)] += 1
        return counts / n

    # 3.3 standard deviations of a frequency out of 6,000 (seeded: the same draws every run); the
    # mixture and the uniform draw differ by 0.09 in exclusion.
    np.testing.assert_allclose(excluded(previous), exclusion(p), atol=0.02)
    # The lowest-q slot (highest skew weight) is left out least; uniform candidates leave each out 1/3.
    assert np.argmin(exclusion(p)) == 2 and exclusion(p)[2] < 0.25 < 0.4 < exclusion(p)[0]
    with_new = previous.copy()
    with_new[2] = np.nan  # stored since the last refresh
    w_new = skew_weights(with_new, -1.0)
    np.testing.assert_allclose(excluded(with_new), exclusion(0.5 / 3 + 0.5 * w_new), atol=0.02)
    np.testing.assert_allclose(excluded(np.full(3, np.nan)), 1 / 3, atol=0.02)
    np.testing.assert_allclose(excluded(previous, skew=0.0), 1 / 3, atol=0.02)
    # Every state when M is None or not below their number.
    np.testing.assert_array_equal(draw_density_candidates(rng, previous, None, 0.5), [0, 1, 2])
    np.testing.assert_array_equal(draw_density_candidates(rng, previous, 3, 0.5), [0, 1, 2])


def test_density_candidate_skew_refreshes_every_state_and_needs_imputation(monkeypatch):
    """A refresh with skew-drawn candidates: every stored state gets a log q (own or imputed), the
    second refresh's candidates lean to the states the first p_skewed weighs most."""
    buffer, venv = make_buffer(
        alpha=-1.0, seed=0, size=1000, density_candidates=200, density_neighbors=1, density_candidate_skew=1.0
    )
    fill([buffer], venv, 800)
    model = QuadraticDensity((N_BITS,))
    buffer.refresh(model)  # no estimate yet: uniform candidates
    valid = buffer.valid_slots()
    b, e = np.unravel_index(valid, buffer.ep_length.shape)
    first = buffer.log_density[b, e].copy()
    assert np.isfinite(first).all()
    w = skew_weights(first, -1.0)
    drawn = record_candidate_draws(monkeypatch)
    stats = buffer.refresh(model)
    assert stats["n_density_candidates"] == 200 and np.isfinite(buffer.log_density[b, e]).all()
    # The candidates hold 1.6x+ the first p_skewed's mass a uniform draw of 200 of 800 holds (0.25).
    assert w[drawn[0]].sum() > 0.4
    for kwargs in (dict(density_candidates=200), dict(density_neighbors=1), {}):
        with pytest.raises(ValueError, match=r"^density_candidate_skew=0\.5 needs density_candidates and density_neighbors"):
            make_buffer(density_candidate_skew=0.5, **kwargs)


def test_impute_log_density_averages_the_k_nearest_usable_estimates():
    points = np.array([[0.0], [1.0], [3.0], [10.0]])
    log_q = np.array([-1.0, -2.0, -4.0, np.nan])  # the NaN estimate is never a neighbour
    queries = np.array([[0.2], [2.9], [9.0]])
    np.testing.assert_array_equal(impute_log_density(points, log_q, queries, 1), [-1.0, -4.0, -4.0])
    np.testing.assert_array_equal(impute_log_density(points, log_q, queries, 2), [-1.5, -3.0, -3.0])
    np.testing.assert_array_equal(impute_log_density(points, log_q, queries, 9), [-7 / 3] * 3)  # k above the usable
    assert np.isnan(impute_log_density(points[3:], log_q[3:], queries, 1)).all()
    assert impute_log_density(points, log_q, np.empty((0, 1)), 2).shape == (0,)
    # Chunked as one block.
    many = np.random.default_rng(0).uniform(0, 10, size=(50, 1))
    np.testing.assert_array_equal(
        impute_log_density(points, log_q, many, 2, chunk_size=7), impute_log_density(points, log_q, many, 2)
    )


class NoisyDensity(QuadraticDensity):
    """log q = -||x||^2 plus Gaussian noise of std ``noise`` nats on every call."""

    def __init__(self, input_shape, noise):
        super().__init__(input_shape)
        self.noise = noise
        self.rng = np.random.default_rng(0)

    def log_prob(self, x, n_samples=10, estimator="iwae"):
        exact = super().log_prob(x, n_samples, estimator)
        return exact + th.as_tensor(self.rng.normal(0.0, self.noise, len(x)), dtype=exact.dtype)


def test_estimator_noise_diagnostic_separates_density_from_noise():
    buf, venv = make_buffer(alpha=-1.0, seed=0, estimator_noise_samples=64)
    fill([buf], venv, 150)
    exact = buf.refresh(QuadraticDensity((N_BITS,)))
    # The same model twice: identical estimates, p_skewed is pure signal.
    assert exact["estimator_noise_tv"] == pytest.approx(0.0, abs=1e-12) and exact["log_density_noise"] == 0.0
    noisy = buf.refresh(NoisyDensity((N_BITS,), noise=20.0))
    # Noise of 20 nats swamps a density spread of 4 nats: the two estimates pick different favourites.
    assert noisy["estimator_noise_tv"] > 0.8 and noisy["log_density_noise"] > 10
    mild = buf.refresh(NoisyDensity((N_BITS,), noise=0.05))
    assert mild["estimator_noise_tv"] < 0.1
    off, _ = make_buffer(alpha=-1.0, estimator_noise_samples=0)
    fill([off], venv, 50)
    assert "estimator_noise_tv" not in off.refresh(QuadraticDensity((N_BITS,)))
    # Nothing is skewed in the MLE phase, so nothing to measure.
    assert "estimator_noise_tv" not in buf.refresh(QuadraticDensity((N_BITS,)), skew=False)


def test_estimator_noise_is_read_beside_its_ess():
    buf, venv = make_buffer(alpha=-1.0, seed=0, estimator_noise_samples=64)
    fill([buf], venv, 150)
    spread = buf.refresh(QuadraticDensity((N_BITS,)))
    # log q = -1000 ||x||^2: with alpha = -1 all of p_skewed sits on the states with the most bits set.
    degenerate = buf.refresh(QuadraticDensity((N_BITS,), scale=1000.0))
    # Both score no noise; only the ESS tells that the degenerate one puts its mass on few states.
    assert spread["estimator_noise_tv"] == degenerate["estimator_noise_tv"] == pytest.approx(0.0, abs=1e-12)
    assert degenerate["estimator_noise_ess_fraction"] < 0.5 * spread["estimator_noise_ess_fraction"]
    assert 0.0 < degenerate["estimator_noise_ess_fraction"] < 1.0


def test_refresh_change_compares_the_same_slots_across_two_models():
    buf, venv = make_buffer(alpha=-1.0, seed=0, estimator_noise_samples=0)
    fill([buf], venv, 100)
    first = buf.refresh(QuadraticDensity((N_BITS,)))
    assert "refresh_change_tv" not in first  # nothing estimated before
    n_first = int(first["n_states"])
    fill([buf], venv, 40)
    same = buf.refresh(QuadraticDensity((N_BITS,)))
    # The same model: no change; only the slots estimated by both refreshes are compared.
    assert same["refresh_change_tv"] == pytest.approx(0.0, abs=1e-12)
    assert same["refresh_change_slots"] == n_first < same["n_states"]
    valid = buf.valid_slots()
    b_idx, e_idx = np.unravel_index(valid, buf.ep_length.shape)
    before = skew_weights(buf.log_density[b_idx, e_idx], -1.0)
    moved = buf.refresh(QuadraticDensity((N_BITS,), scale=3.0))
    after = skew_weights(buf.log_density[b_idx, e_idx], -1.0)
    assert moved["refresh_change_tv"] == pytest.approx(0.5 * np.abs(before - after).sum(), rel=1e-9)
    assert moved["refresh_change_tv"] > 0.01
    # Nothing skewed, nothing to compare.
    assert "refresh_change_tv" not in buf.refresh(QuadraticDensity((N_BITS,)), skew=False)


class NonFiniteDensity(QuadraticDensity):
    def log_prob(self, x, n_samples=10, estimator="iwae"):
        out = super().log_prob(x, n_samples, estimator)
        out[0], out[1] = float("nan"), float("inf")
        return out


def test_nan_and_inf_estimates_are_never_drawn():
    buf, venv = make_buffer(alpha=-1.0, seed=0, refresh_chunk_size=10_000, estimator_noise_samples=0)
    fill([buf], venv, 100)
    stats = buf.refresh(NonFiniteDensity((N_BITS,)))
    assert stats["n_unusable_log_density"] == 2.0
    first_two = set(buf.valid_slots()[:2].tolist())
    sb, se = buf.sample_skewed_slots(20_000)
    drawn = set(np.ravel_multi_index((sb, se), buf.ep_length.shape).tolist())
    assert not drawn & first_two


def test_mle_phase_is_uniform_and_alpha_zero_is_uniform():
    for kwargs, skew in [({"alpha": -1.0}, False), ({"alpha": 0.0}, True)]:
        buf, venv = make_buffer(**kwargs)
        fill([buf], venv, 100)
        stats = buf.refresh(QuadraticDensity((N_BITS,)), skew=skew)
        assert not buf.skew_active and stats["ess_fraction"] == 1.0
        np.testing.assert_allclose(sir_probabilities(buf._sir), 1 / buf.valid_slots().size)


def test_in_progress_and_overwritten_slots_never_sampled():
    size = 23  # not a multiple of the episode length: wrap-around splits episodes
    buf, venv = make_buffer(size=size, seed=1)
    obs = fill([buf], venv, 40)
    buf.refresh(QuadraticDensity((N_BITS,)))
    table_slots = set(buf.valid_slots().tolist())
    # Two more steps: overwrite slots of a complete episode and start an in-progress one.
    fill([buf], venv, 2, seed=5, start_obs=obs)
    for _ in range(5):
        b, e = buf.sample_skewed_slots(5000)
        flat = set(np.ravel_multi_index((b, e), buf.ep_length.shape).tolist())
        assert all(buf.ep_length.reshape(-1)[i] > 0 for i in flat)
        # Overwritten slots are not in the table until the next refresh.
        assert flat <= table_slots
    # The overwritten episode's remainder is still in the table but has ep_length 0: never drawn.
    stale = np.flatnonzero(buf._in_table & (buf.ep_length == 0))
    assert stale.size > 0
    b, e = buf.sample_skewed_slots(20_000)
    assert not set(np.ravel_multi_index((b, e), buf.ep_length.shape).tolist()) & set(stale.tolist())
    # RL batches too only use complete episodes.
    s = buf.sample(512)
    assert s.rewards.shape == (512, 1)


def test_sampling_before_first_episode_raises():
    buf, venv = make_buffer()
    fill([buf], venv, 0)
    with pytest.raises(RuntimeError, match="end of the first episode"):
        buf.sample(8)
    with pytest.raises(RuntimeError, match="first episode"):
        buf.refresh(QuadraticDensity((N_BITS,)))
    assert buf.sample_exploration_goals(3) is None


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(alpha=0.5), "alpha"),
        (dict(alpha=float("nan")), "alpha"),
        (dict(rollout_goal_fraction=0.5), "sum to 1"),
        (dict(skewed_goal_fraction=-0.1, rollout_goal_fraction=0.8), "skewed_goal_fraction"),
        (dict(density_estimator="mc"), "density_estimator"),
        (dict(n_importance_samples=0), "n_importance_samples"),
        (dict(estimator_noise_samples=-1), "estimator_noise_samples"),
        (dict(alpha=float("-inf")), "alpha must be a number <= 0 and finite"),
        (dict(n_sampled_goal=-1), "n_sampled_goal must be an integer >= 0"),
        (dict(n_sampled_goal=True), "n_sampled_goal must be an integer >= 0"),
        (dict(goal_selection_strategy="last"), "goal_selection_strategy must be 'future', 'final' or 'episode'"),
        (dict(goal_selection_strategy=0), "goal_selection_strategy must be"),
        (
            dict(n_sampled_goal=2, rollout_goal_fraction=0.2, future_goal_fraction=0.8, skewed_goal_fraction=0.0),
            r"^n_sampled_goal=2 and rollout_goal_fraction=0.2 disagree .*: pass rollout_goal_fraction=1/3 with the "
            r"other fractions summing to 2/3, or n_sampled_goal=4, or leave out n_sampled_goal$",
        ),
        (
            dict(n_sampled_goal=3, rollout_goal_fraction=0.3, future_goal_fraction=0.7, skewed_goal_fraction=0.0),
            r"1/4 .* 3/4, or leave out n_sampled_goal$",
        ),
        (dict(n_sampled_goal=2, skewed_goal_fraction=0.0), "sum to 1"),
    ],
)
def test_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        make_buffer(**kwargs)


def fractions_of(buffer):
    return [buffer.goal_fractions[f"{s}_goal_fraction"] for s in ("rollout", "future", "skewed", "prior")]


@pytest.mark.parametrize(
    "kwargs, expected",
    [
        (dict(), [0.2, 0.3, 0.5, 0.0]),  # the paper's mix (App. C.3)
        (dict(goal_selection_strategy="final"), [0.2, 0.3, 0.5, 0.0]),  # the strategy never sets the mix
        (dict(n_sampled_goal=2), [1 / 3, 2 / 3, 0.0, 0.0]),  # HER's mix
        (dict(n_sampled_goal=0), [1.0, 0.0, 0.0, 0.0]),
        (dict(n_sampled_goal=4, goal_selection_strategy="episode"), [0.2, 0.8, 0.0, 0.0]),
        (dict(n_sampled_goal=4, skewed_goal_fraction=0.5), [0.2, 0.3, 0.5, 0.0]),  # agreeing fractions
        (dict(n_sampled_goal=2, future_goal_fraction=2 / 3, skewed_goal_fraction=0.0), [1 / 3, 2 / 3, 0.0, 0.0]),
        (dict(n_sampled_goal=1, rollout_goal_fraction=0.5, skewed_goal_fraction=0.2), [0.5, 0.3, 0.2, 0.0]),
        (dict(rollout_goal_fraction=0.5, future_goal_fraction=0.5, skewed_goal_fraction=0.0), [0.5, 0.5, 0.0, 0.0]),
    ],
)
def test_goal_mix_from_her_arguments_and_fractions(kwargs, expected):
    buffer, _ = make_buffer(**kwargs)
    np.testing.assert_allclose(fractions_of(buffer), expected, rtol=0, atol=1e-12)


def test_n_sampled_goal_passed_by_position_and_forwarded_defaults():
    venv = make_venv()
    positional = SkewFitReplayBuffer(200, venv.observation_space, venv.action_space, venv, "auto", 1, False, True, 2, "final")
    assert fractions_of(positional) == pytest.approx([1 / 3, 2 / 3, 0.0, 0.0])
    assert positional.goal_selection_strategy == GoalSelectionStrategy.FINAL

    class Forwarding(SkewFitReplayBuffer):
        """A subclass whose signature gives HER's defaults, as LatentSkewFitReplayBuffer's does."""

        def __init__(self, *args, n_sampled_goal=4, goal_selection_strategy="future", **kwargs):
            super().__init__(*args, n_sampled_goal=n_sampled_goal, goal_selection_strategy=goal_selection_strategy, **kwargs)

    args = (200, venv.observation_space, venv.action_space, venv)
    assert fractions_of(Forwarding(*args)) == pytest.approx([0.2, 0.3, 0.5, 0.0])
    assert fractions_of(Forwarding(*args, rollout_goal_fraction=0.25, future_goal_fraction=0.25)) == pytest.approx(
        [0.25, 0.25, 0.5, 0.0]
    )
    assert fractions_of(Forwarding(*args, n_sampled_goal=1)) == pytest.approx([0.5, 0.5, 0.0, 0.0])


def test_density_model_shape_mismatch():
    buf, venv = make_buffer()
    fill([buf], venv, 20)
    with pytest.raises(ValueError, match=r"density model input shape \(3,\).*\(4,\)"):
        buf.refresh(QuadraticDensity((3,)))


@pytest.mark.parametrize("algo", [SAC, TD3, TQC])
def test_drop_in_with_algorithms_and_save_load(algo, tmp_path):
    env = BitFlippingEnv(n_bits=N_BITS, continuous=True, max_steps=EP_LEN)
    model = algo(
        "MultiInputPolicy",
        env,
        replay_buffer_class=SkewFitReplayBuffer,
        replay_buffer_kwargs=dict(alpha=-1.0),
        learning_starts=20,
        buffer_size=500,
        batch_size=32,
        policy_kwargs=dict(net_arch=[16]),
        seed=0,
    )
    model.learn(40)
    buf = model.replay_buffer
    buf.refresh(QuadraticDensity((N_BITS,)))
    model.learn(20, reset_num_timesteps=False)  # learning with a skewed table in place
    path = tmp_path / "buffer.pkl"
    model.save_replay_buffer(path)
    model.save(tmp_path / "model.zip")

    loaded = algo.load(tmp_path / "model.zip", env=env)
    loaded.load_replay_buffer(path, truncate_last_traj=False)
    new = loaded.replay_buffer
    assert isinstance(new, SkewFitReplayBuffer)
    np.testing.assert_array_equal(new.log_density, buf.log_density)
    np.testing.assert_array_equal(new._in_table, buf._in_table)
    np.testing.assert_array_equal(new._sir.cdf, buf._sir.cdf)
    np.testing.assert_array_equal(new._sir.items, buf._sir.items)
    assert new.alpha == -1.0 and new.skew_active
    # Same SIR generator state -> the same skewed draws.
    np.testing.assert_array_equal(new.sample_skewed_goals(50), buf.sample_skewed_goals(50))
    np.random.seed(3)
    a = new.sample(16)
    assert a.rewards.shape == (16, 1)


def test_max_weight_ratio_truncates_p_skewed():
    buf, venv = make_buffer(alpha=-1.0, max_weight_ratio=2.0, seed=0)
    fill([buf], venv, 100)
    buf.refresh(QuadraticDensity((N_BITS,), scale=20.0))  # a steep density: very uneven weights
    p = sir_probabilities(buf._sir)
    assert p.max() * p.size <= 2.0 + 1e-9
    assert p.sum() == pytest.approx(1.0)
    with pytest.raises(ValueError, match="max_weight_ratio"):
        make_buffer(max_weight_ratio=0.5)


@pytest.mark.parametrize("algo", [SAC, TD3])
def test_learn_reproduces_her_replay_buffer_end_to_end(algo):
    """SkewFitReplayBuffer in HER configuration, under model.learn with the model's seed, ends with
    exactly the parameters HerReplayBuffer gives (no draw from numpy's global stream of its own)."""

    def trained(buffer_class, kwargs):
        env = make_venv()
        model = algo(
            "MultiInputPolicy",
            env,
            replay_buffer_class=buffer_class,
            replay_buffer_kwargs=kwargs,
            learning_starts=20,
            batch_size=16,
            buffer_size=500,
            policy_kwargs=dict(net_arch=[8]),
            seed=3,
        )
        model.learn(120)
        return th.cat([p.detach().flatten() for p in model.policy.parameters()])

    her = trained(HerReplayBuffer, dict(n_sampled_goal=4, goal_selection_strategy="future"))
    skew = trained(
        SkewFitReplayBuffer,
        dict(rollout_goal_fraction=0.2, future_goal_fraction=0.8, skewed_goal_fraction=0.0, prior_goal_fraction=0.0),
    )
    assert th.equal(her, skew)
    assert th.equal(her, trained(SkewFitReplayBuffer, dict(n_sampled_goal=4, goal_selection_strategy="future")))


def test_unseeded_buffer_leaves_the_global_stream_alone():
    np.random.seed(5)
    expected = np.random.random(3)
    np.random.seed(5)
    a, _ = make_buffer()
    assert np.array_equal(np.random.random(3), expected)
    # Its private stream still follows the global seed: two runs with one seed agree.
    np.random.seed(5)
    b, _ = make_buffer()
    assert a.rng.integers(0, 2**31, 4).tolist() == b.rng.integers(0, 2**31, 4).tolist()


def test_pickle_of_a_partly_filled_buffer_holds_only_its_filled_part():
    import pickle

    buf, venv = make_buffer(size=20000, alpha=-1.0)
    her, _ = make_buffer(HerReplayBuffer, size=20000, venv=venv)
    obs = fill([buf, her], venv, 37)
    buf.refresh(QuadraticDensity((N_BITS,)))
    data = pickle.dumps(buf)
    assert len(data) < 0.1 * len(pickle.dumps(her))
    loaded = pickle.loads(data)
    loaded.set_env(venv)
    for name in ("actions", "rewards", "dones", "timeouts", "ep_start", "ep_length", "log_density", "_in_table"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(buf, name), err_msg=name)
    for key in buf.observations:
        np.testing.assert_array_equal(loaded.observations[key], buf.observations[key])
        np.testing.assert_array_equal(loaded.next_observations[key], buf.next_observations[key])
    assert loaded.infos.shape == buf.infos.shape and loaded.infos[-1, 0] == {}
    np.random.seed(0)
    a = buf.sample(32)
    np.random.seed(0)
    b = loaded.sample(32)
    for key in a.observations:
        th.testing.assert_close(a.observations[key], b.observations[key], rtol=0, atol=0)
    th.testing.assert_close(a.rewards, b.rewards, rtol=0, atol=0)
    fill([buf, loaded], venv, 20, seed=1, start_obs=obs)
    np.testing.assert_array_equal(loaded.ep_length, buf.ep_length)
    # A full ring is pickled whole, as HerReplayBuffer.
    full, venv = make_buffer(size=30)
    fill([full], venv, 40)
    assert pickle.loads(pickle.dumps(full)).observations["observation"].shape == full.observations["observation"].shape
