"""A native Gymnasium vector environment: N Furuta plants stepped in one compiled call.

``gymnasium.make_vec("FurutaNav-v0", num_envs=N, vectorization_mode="vector_entry_point")``
builds a :class:`FurutaVectorEnv`. Sub-environment ``i`` draws from its own
generator, seeded with ``seed + i`` like :class:`gymnasium.vector.SyncVectorEnv`
does, so with the same seeds and actions it returns exactly what N single
``FurutaEnv`` (in a SyncVectorEnv) return, step for step.

Autoreset
---------
``autoreset_mode`` is one of Gymnasium 1.x's :class:`~gymnasium.vector.AutoresetMode`:

* ``NEXT_STEP`` (default, as SyncVectorEnv): the step after an episode ends
  resets that sub-environment, ignores its action and returns its first
  observation with reward 0 and terminated = truncated = False.
* ``SAME_STEP``: a sub-environment that ends is reset in the same step; its
  last observation and info are in ``info["final_obs"]`` and
  ``info["final_info"]`` (masked with ``info["_final_obs"]``).
* ``DISABLED``: no autoreset; call ``reset(options={"reset_mask": mask})``.

Truncation happens after ``max_episode_steps`` (passed by ``make_vec`` from
the registration), as the TimeLimit wrapper would.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.error import ResetNeeded
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from furuta_gym.batch import (
    F_CMD,
    F_REWARD,
    F_T1,
    F_TARGET,
    F_TERMINATED,
    F_TIME,
    F_TMAG,
    F_W,
    INFO_KEYS,
    FurutaBatch,
)
from furuta_gym.config import FurutaConfig
from furuta_gym.envs import action_space, observation_space, render_fps
from furuta_gym.observation import AgentObservation
from furuta_gym.tasks import HOLD, Task

__all__ = ["FurutaVectorEnv"]

# Columns of the batch's float state holding the scalar info entries, in INFO_KEYS order
# (between "state" and "diverged").
_SCALAR_COLUMNS = np.array([F_W, F_TMAG, F_CMD, F_TARGET, F_T1, F_TIME])
assert INFO_KEYS[0] == "state" and INFO_KEYS[-1] == "diverged"
assert len(INFO_KEYS) == len(_SCALAR_COLUMNS) + 2


class FurutaVectorEnv(VectorEnv):
    """``num_envs`` Furuta environments in one batch (see the module docstring).

    Parameters
    ----------
    num_envs : int
        Number of sub-environments.
    task : {"hold", "nav", "swingup"}
    max_episode_steps : int, optional
        Truncate episodes after this many steps (None: never).
    autoreset_mode : AutoresetMode or str
        NEXT_STEP (default), SAME_STEP or DISABLED.
    render_mode : {"rgb_array"}, optional
        ``render()`` returns one frame per sub-environment.
    **options
        The options of :class:`furuta_gym.config.FurutaConfig`, shared by all
        sub-environments.
    """

    def __init__(
        self,
        num_envs: int = 1,
        task: Task = HOLD,
        *,
        max_episode_steps: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        render_mode: str | None = None,
        **options: Any,
    ) -> None:
        self.config = FurutaConfig.from_options(task=task, **options)
        self._batch = FurutaBatch(self.config, num_envs)
        self.num_envs = self._batch.num_envs
        try:
            self.autoreset_mode = AutoresetMode(autoreset_mode)
        except ValueError:
            valid = [m.value for m in AutoresetMode]
            raise ValueError(f"unknown autoreset_mode={autoreset_mode!r}; valid: {valid}") from None
        if max_episode_steps is not None and (
            isinstance(max_episode_steps, bool)
            or not isinstance(max_episode_steps, (int, np.integer))
            or max_episode_steps < 1
        ):
            raise ValueError(
                f"max_episode_steps must be a positive integer, got {max_episode_steps!r}"
            )
        self.max_episode_steps = max_episode_steps
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"unknown render_mode={render_mode!r}; valid: ['rgb_array']")
        self.render_mode = render_mode
        self.metadata = {
            "render_modes": ["rgb_array"],
            "render_fps": render_fps(self.config),
            "autoreset_mode": self.autoreset_mode,
        }
        agent = AgentObservation(
            self.num_envs,
            self.config.mask_theta1,
            self.config.history,
            self.config.command_filter,
            dt=self.config.dt,
            raw_size=self._batch.obs.shape[1],
        )
        self._agent = None if agent.identity else agent
        self.single_observation_space = agent.space(observation_space(self.config.task))
        self.single_action_space = action_space()
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._rngs: list[np.random.Generator] = []
        self._was_reset = False
        self._actions = np.zeros(self.num_envs)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._present = np.ones((len(INFO_KEYS), self.num_envs), dtype=bool)  # info masks
        self._renderers: list[Any] = []

    # ------------------------------------------------------------------ seeding
    def _seed(self, seed: int | list[int | None] | None) -> None:
        n = self.num_envs
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            seeds = [int(seed) + i for i in range(n)]
        else:
            if not isinstance(seed, (list, tuple, np.ndarray)):
                raise ValueError(
                    f"reset(seed=...) takes an int, a list of {n} ints (or None), or None; "
                    f"got {seed!r}"
                )
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"reset(seed=...) needs {n} seeds, got {len(seeds)}")
        for s in seeds:
            ok = s is None or (isinstance(s, (int, np.integer)) and not isinstance(s, bool))
            if not ok or (s is not None and s < 0):
                raise ValueError(f"seeds must be integers >= 0 or None, got {s!r}")
        if not self._rngs:
            self._rngs = [seeding.np_random(s)[0] for s in seeds]
        else:
            for i, s in enumerate(seeds):
                if s is not None:
                    self._rngs[i] = seeding.np_random(s)[0]

    @property
    def batch(self) -> FurutaBatch:
        """The simulator under this vector env: one row per sub-environment."""
        return self._batch

    @property
    def np_randoms(self) -> tuple[np.random.Generator, ...]:
        """Each sub-environment's generator."""
        return tuple(self._rngs)

    # ---------------------------------------------------------------------- api
    def reset(
        self,
        *,
        seed: int | list[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ):
        """Reset all sub-environments, or those in ``options["reset_mask"]``.

        ``options["state"]`` (num_envs, 4) sets the initial true states.
        """
        self._seed(seed)
        super().reset(seed=seed if isinstance(seed, (int, np.integer)) else None)
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        states = options.pop("state", None)
        if options:
            raise ValueError(f"unknown reset options {sorted(options)}; valid: reset_mask, state")
        if mask is None:
            mask = np.ones(self.num_envs, dtype=bool)
        else:
            mask = np.asarray(mask)
            if mask.shape != (self.num_envs,) or mask.dtype != np.bool_:
                raise ValueError(f"reset_mask must be a bool array of shape ({self.num_envs},)")
        if states is not None:
            states = np.asarray(states, dtype=np.float64)
            if states.shape != (self.num_envs, 4) or not np.all(np.isfinite(states)):
                raise ValueError(f"options['state'] must be finite with shape ({self.num_envs}, 4)")
        rows = np.flatnonzero(mask)
        self._batch.reset_envs(
            rows, [self._rngs[i] for i in rows], None if states is None else states[rows]
        )
        self._autoreset[mask] = False
        self._was_reset = True
        if self._agent is not None:
            self._agent.reset(rows, self._batch.obs[rows])
            return self._agent.obs.copy(), self._infos()
        return self._batch.obs.copy(), self._infos()

    def step(self, actions: Any):
        obs, rewards, terminated, truncated, final = self.advance(actions)
        infos = self._infos()
        if final is not None:
            ended, final_obs, final_infos = final
            done = np.zeros(self.num_envs, dtype=bool)
            done[ended] = True
            obs_column = np.full(self.num_envs, None, dtype=object)
            for i, o in zip(ended, final_obs, strict=True):
                obs_column[i] = o
            infos["final_obs"], infos["_final_obs"] = obs_column, done
            infos["final_info"], infos["_final_info"] = (
                _stack(final_infos, ended, self.num_envs),
                done,
            )
        return obs, rewards, terminated, truncated, infos

    def advance(self, actions: Any):
        """Step without building the info dict (for fast adapters such as the SB3 VecEnv).

        Returns ``(obs, rewards, terminated, truncated, final)``. With SAME_STEP
        autoreset, ``final`` is ``(ended, final_obs, final_infos)`` for the
        sub-environments that ended and were reset (indices, their last
        observations, their last per-env info dicts), else None.
        """
        batch = self._batch
        if not self._was_reset:
            raise ResetNeeded("Cannot call step() before calling reset()")
        a = np.asarray(actions)
        if a.shape != (self.num_envs, 1):
            raise ValueError(f"actions must have shape ({self.num_envs}, 1), got {a.shape}")
        if a.dtype.kind not in "fiu":  # real numbers (not bool, complex or object)
            raise ValueError(f"actions must be real, got dtype {a.dtype}")
        self._actions[:] = a[:, 0]
        if np.count_nonzero(np.isfinite(self._actions)) < self.num_envs:
            raise ValueError("actions must be finite")

        pending = self._autoreset
        # (cheaper than .any() on small arrays)
        any_pending: bool | np.bool_ = np.count_nonzero(pending) > 0
        if any_pending and self.autoreset_mode == AutoresetMode.DISABLED:
            raise RuntimeError(
                "sub-environments "
                f"{np.flatnonzero(pending).tolist()} have ended: reset them with "
                "reset(options={'reset_mask': mask}) (autoreset_mode=DISABLED)"
            )
        any_pending = any_pending and self.autoreset_mode == AutoresetMode.NEXT_STEP
        if any_pending:
            rows = np.flatnonzero(pending)
            batch.reset_envs(rows, [self._rngs[i] for i in rows])
            batch.set_skip(pending)
        if batch.step(self._actions):
            for i in batch.envs_needing_noise():
                batch.refill_noise(i, self._rngs[i])
        if any_pending:
            batch.set_skip(None)

        agent = self._agent
        if agent is None:
            obs = batch.obs.copy()
        else:
            agent.push(batch.obs, self._actions)
            if any_pending:
                agent.reset(rows, batch.obs[rows])
            obs = agent.obs.copy()
        rewards = batch.fs[:, F_REWARD].copy()
        terminated = batch.fs[:, F_TERMINATED] > 0.0
        if self.max_episode_steps is not None:
            truncated = batch.steps >= self.max_episode_steps
        else:
            truncated = np.zeros(self.num_envs, dtype=bool)
        if any_pending:
            rewards[pending] = 0.0
            terminated[pending] = False
            truncated[pending] = False
        done = terminated | truncated

        final = None
        if self.autoreset_mode == AutoresetMode.SAME_STEP and np.count_nonzero(done):
            ended = np.flatnonzero(done)
            final = (ended, obs[ended], batch.infos(ended))
            batch.reset_envs(ended, [self._rngs[i] for i in ended])
            if agent is None:
                obs[ended] = batch.obs[ended]
            else:
                agent.reset(ended, batch.obs[ended])
                obs[ended] = agent.obs[ended]
        self._autoreset = done
        return obs, rewards, terminated, truncated, final

    def _infos(self) -> dict[str, Any]:
        b = self._batch
        # One gather for the scalar entries and one allocation for all the masks.
        scalars = b.fs.T.take(_SCALAR_COLUMNS, axis=0)  # (6, N), C-contiguous rows
        present = self._present.copy()
        infos: dict[str, Any] = {"state": b.x.copy(), "_state": present[0]}
        for k, key in enumerate(INFO_KEYS[1:-1]):
            infos[key] = scalars[k]
            infos["_" + key] = present[k + 1]
        infos["diverged"], infos["_diverged"] = b.diverged, present[-1]
        # Sub-environments whose command source has no target: NaN, masked out.
        np.equal(infos["target"], infos["target"], out=infos["_target"])
        return infos

    # --------------------------------------------------------------- outside
    def set_command(self, commands: Any) -> None:
        """Set every sub-environment's switches (commands="manual"): array of -1/0/+1."""
        if self.config.commands != "manual":
            raise RuntimeError(f"set_command needs commands='manual', not {self.config.commands!r}")
        c = np.asarray(commands, dtype=np.float64)
        if c.shape != (self.num_envs,) or not np.all(np.isin(c, (-1.0, 0.0, 1.0))):
            raise ValueError(f"commands must be -1, 0 or +1 with shape ({self.num_envs},)")
        self._batch.set_command(slice(None), c)

    def render(self):
        if self.render_mode is None:
            return None
        from furuta_gym.render import FurutaRenderer

        while len(self._renderers) < self.num_envs:
            self._renderers.append(FurutaRenderer("rgb_array", fps=50))
        return tuple(r.draw_batch(self._batch, i) for i, r in enumerate(self._renderers))

    def close_extras(self, **kwargs: Any) -> None:
        for r in self._renderers:
            r.close()
        self._renderers = []


def _stack(infos: list[dict[str, Any]], rows: np.ndarray, n: int) -> dict[str, Any]:
    """Per-env info dicts of ``rows`` as a vector info (arrays of length n with masks)."""
    out: dict[str, Any] = {}
    for key in INFO_KEYS:
        column: np.ndarray
        if key == "state":
            column = np.zeros((n, 4))
        else:
            column = np.zeros(n, dtype=bool if key == "diverged" else np.float64)
        mask = np.zeros(n, dtype=bool)
        for i, info in zip(rows, infos, strict=True):
            value = info[key]
            column[i] = np.nan if value is None else value
            mask[i] = value is not None
        out[key], out["_" + key] = column, mask
    return out
