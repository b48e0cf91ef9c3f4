"""Exploration goals: the goal an episode is collected with (Alg. 2 l. 5-6).

:class:`ExplorationGoalVecEnv` replaces the env's own goal at every episode start with one drawn
from p_skewed over the replay buffer (Skew-Fit) or from the generative model q_phi^G (RIG), and
recomputes the rewards, and ``info["is_success"]``, against it (the env's own verdict on its own
goal is kept as ``info["env_goal_is_success"]``). It needs a goal sampler (the
:class:`~sb3_skewfit.buffers.SkewFitReplayBuffer`), attached by the
:class:`~sb3_skewfit.callbacks.VAETrainingCallback` at the start of training; until then, and
always in evaluation envs (no sampler attached), the env's own goals pass through unchanged. Once
a sampler is attached, training never sees an env goal: while the buffer holds no complete episode
to draw from (the first episodes), an episode's goal is its own start state.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper, unwrap_vec_wrapper

EXPLORATION_GOAL_SOURCES = ("skewed", "prior", "env")


class GoalSampler(Protocol):
    def sample_exploration_goals(self, n: int, source: str = "skewed") -> np.ndarray | None: ...


def check_goal_source(source: str) -> str:
    if source not in EXPLORATION_GOAL_SOURCES:
        raise ValueError(
            f"exploration goal source must be one of {EXPLORATION_GOAL_SOURCES} "
            f"('skewed': p_skewed buffer states, 'prior': VAE prior, 'env': the env's own goals), got {source!r}"
        )
    return source


def exploration_wrapper(env: VecEnv) -> ExplorationGoalVecEnv | None:
    """The :class:`ExplorationGoalVecEnv` (or subclass) in ``env``'s wrapper chain, or None."""
    return unwrap_vec_wrapper(env, ExplorationGoalVecEnv)


class ExplorationGoalVecEnv(VecEnvWrapper):
    """Swaps each episode's desired goal for an exploration goal and recomputes rewards against it.

    :param venv: a VecEnv of Dict goal envs with a vectorised ``compute_reward``
    :param source: ``"skewed"`` (sample a stored state from p_skewed: Skew-Fit on door / pickup),
        ``"prior"`` (sample q_phi^G: RIG, and Skew-Fit on the pusher, Table 3) or ``"env"`` (keep
        the env's goals: plain HER)
    :param sampler: the goal sampler; usually attached later with :meth:`attach`
    """

    def __init__(self, venv: VecEnv, source: str = "skewed", sampler: GoalSampler | None = None):
        super().__init__(venv)
        self.source = check_goal_source(source)
        self.sampler = sampler
        self.goals: np.ndarray | None = None  # current exploration goal per env; None = env's own
        self.n_exploration_goals = 0
        self.steps_since_reset = 0  # env steps since the last reset() (all envs step together)
        self._obs: dict[str, np.ndarray] | None = None  # the last observation returned
        self._has_success: bool | None = None  # whether the env offers compute_success

    def attach(self, sampler: GoalSampler, source: str | None = None) -> None:
        """Start drawing exploration goals from ``sampler`` (from the next episode start on)."""
        self.sampler = sampler
        if source is not None:
            self.source = check_goal_source(source)

    def restart_goals(self) -> dict[str, np.ndarray] | None:
        """Give the episodes that have just started (no step since :meth:`reset`) exploration
        goals, for a sampler attached after the reset (SB3's ``learn`` resets before the
        callbacks start). Later in an episode its goal is kept.

        :return: the current observation with the new goals, or None if nothing changed
        """
        if self.steps_since_reset or self._obs is None:
            return None
        new_goals = self._draw(self.num_envs, self._obs["achieved_goal"])
        if new_goals is None:
            return None
        obs = {k: np.array(v) for k, v in self._obs.items()}
        self.goals = new_goals.astype(obs["desired_goal"].dtype).reshape(obs["desired_goal"].shape)
        self.n_exploration_goals += self.num_envs
        obs["desired_goal"] = self.goals.copy()
        self._obs = obs
        return {k: v.copy() for k, v in obs.items()}

    def _draw(self, n: int, achieved: np.ndarray) -> np.ndarray | None:
        """Exploration goals for ``n`` starting episodes whose start states are ``achieved``; None
        keeps the env's goals (no sampler, or source ``"env"``). Before the sampler can draw (no
        complete episode stored), the start states themselves: the env's goals (the evaluation
        stream's twin) are never trained on."""
        if self.sampler is None or self.source == "env":
            return None
        goals = self.sampler.sample_exploration_goals(n, source=self.source)
        return np.array(achieved, copy=True) if goals is None else goals

    def _compute_reward(self, achieved: np.ndarray, desired: np.ndarray, infos: list[dict[str, Any]]) -> np.ndarray:
        rewards = self.venv.env_method("compute_reward", achieved, desired, infos, indices=[0])[0]
        return np.asarray(rewards, dtype=np.float32).reshape(-1)

    def _score_success(self, achieved: np.ndarray, infos: list[dict[str, Any]]) -> None:
        """``is_success`` against the exploration goal, so SB3's ``rollout/success_rate`` measures the
        goal the episode was given; the env's own is kept as ``env_goal_is_success``. An env without
        ``compute_success(achieved_goal, desired_goal, info)`` reports no ``is_success``."""
        if self._has_success is None:
            self._has_success = bool(self.venv.has_attr("compute_success"))
        success = None
        if self._has_success:
            success = np.asarray(
                self.venv.env_method("compute_success", achieved, self.goals, infos, indices=[0])[0], dtype=np.float64
            ).reshape(-1)
        for i, info in enumerate(infos):
            if "is_success" in info:
                info["env_goal_is_success"] = info.pop("is_success")
            if success is not None:
                info["is_success"] = float(success[i])

    def _start_episodes(self, obs: dict[str, np.ndarray], env_indices: np.ndarray) -> None:
        """Choose the goals of the episodes starting in ``env_indices`` (Alg. 2 l. 5-6) and write
        the current goals into ``obs``; ``self.goals`` stays None while the env's own goals serve."""
        if env_indices.size:
            new_goals = self._draw(env_indices.size, obs["achieved_goal"][env_indices])
            if new_goals is not None:
                if self.goals is None:
                    self.goals = obs["desired_goal"].copy()
                self.goals[env_indices] = new_goals.astype(self.goals.dtype).reshape(self.goals[env_indices].shape)
                self.n_exploration_goals += env_indices.size
        if self.goals is not None:
            obs["desired_goal"] = self.goals.copy()

    def _finish_step(self, obs: dict[str, np.ndarray], rewards: np.ndarray, dones: np.ndarray, infos: list[dict]):
        """Score the step against the current goals, then start the goals of the next episodes."""
        if self.goals is not None:
            # The step that ended an episode is scored against that episode's goal.
            achieved = obs["achieved_goal"].copy()
            for i in np.flatnonzero(dones):
                terminal = infos[i].get("terminal_observation")
                if terminal is not None:
                    achieved[i] = terminal["achieved_goal"]
                    terminal["desired_goal"] = self.goals[i].copy()
            rewards = self._compute_reward(achieved, self.goals, [dict(info) for info in infos])
            exploring = self.sampler is not None and self.source != "env"
            for info in infos:
                info["exploration_goal"] = exploring
            if exploring:
                self._score_success(achieved, infos)
        self._start_episodes(obs, np.flatnonzero(dones))
        self.steps_since_reset += 1
        self._obs = obs
        return obs, rewards, dones, infos

    def reset(self):
        obs = self.venv.reset()
        self.goals = None
        self._start_episodes(obs, np.arange(self.num_envs))
        self.steps_since_reset = 0
        self._obs = obs
        return obs

    def step_wait(self):
        return self._finish_step(*self.venv.step_wait())
