"""Stable-Baselines3: DummyVecEnv of single envs against the native VecEnv, and PPO with each.

The candidates, at the same N:

* ``"dummy"``: ``make_vec_env(env_id, n_envs=N)``, N ``gymnasium.make`` envs
  (each in a Monitor) in SB3's DummyVecEnv;
* ``"native"``: :class:`agents.vec_env.FurutaSB3VecEnv` with
  ``info_keys=()``, as ``furuta train`` builds it;
* ``"native_info"`` (env-only figures): the same with every info key.

:func:`vec_env_rates` times ``env.step`` with random actions drawn beforehand.
:func:`ppo_rates` trains PPO with the project's hyperparameters
(``agents/hyperparams/ppo.yml``, VecNormalize included) on each candidate,
alternating one rollout of each (``learn`` on one rollout at a time; the
first rollout is a warm-up and is not counted). A callback times the rollout
collection (``on_rollout_start`` to ``on_rollout_end``); the rest of each
``learn`` call is the gradient update. Collection steps/s is what the native
VecEnv speeds up; training steps/s (collection + update) is what a run sees.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from benchmarks.timing import Stopwatch, interleaved, summary

__all__ = ["VEC_ENVS", "make_vec_env_of", "ppo_rates", "vec_env_rates"]

VEC_ENVS = ("dummy", "native", "native_info")


def make_vec_env_of(kind: str, env_id: str, n_envs: int, seed: int = 0) -> Any:
    """The SB3 VecEnv ``kind`` (one of :data:`VEC_ENVS`) of ``n_envs`` environments."""
    if kind == "dummy":
        from stable_baselines3.common.env_util import make_vec_env

        import furuta_gym  # noqa: F401  (registers the envs)

        return make_vec_env(env_id, n_envs=n_envs, seed=seed)
    if kind in ("native", "native_info"):
        from agents.vec_env import INFO_KEYS, FurutaSB3VecEnv

        keys = INFO_KEYS if kind == "native_info" else ()
        return FurutaSB3VecEnv(env_id, n_envs, seed=seed, info_keys=keys)
    raise ValueError(f"unknown VecEnv kind {kind!r}; valid: {', '.join(VEC_ENVS)}")


def vec_env_rates(
    env_id: str = "FurutaHold-v0",
    n_envs: int = 16,
    steps: int = 1000,
    repeat: int = 3,
    seed: int = 0,
    kinds: tuple[str, ...] = VEC_ENVS,
) -> dict[str, dict[str, Any]]:
    """Env-steps/s of ``VecEnv.step`` for each kind, interleaved, with uniform random actions.

    Returns ``{kind: summary}`` (:func:`benchmarks.timing.summary`, rates in env-steps/s).
    """
    actions = np.random.default_rng(seed).uniform(-1, 1, (steps, n_envs, 1)).astype(np.float32)
    runs: dict[str, Callable[[], tuple[float, float]]] = {}
    envs = []
    for kind in kinds:
        env = make_vec_env_of(kind, env_id, n_envs, seed)
        env.reset()
        envs.append(env)

        def run(env: Any = env) -> tuple[float, float]:
            step = env.step
            with Stopwatch() as clock:
                for a in actions:
                    step(a)
            return clock.seconds

        runs[kind] = run
    rates = interleaved(runs, repeat, dict.fromkeys(kinds, steps * n_envs))
    for env in envs:
        env.close()
    return rates


class _RolloutTimer(BaseCallback):
    """SB3 callback recording the (wall, CPU) seconds of each rollout collection."""

    def __init__(self) -> None:
        super().__init__()
        self.collect: list[tuple[float, float]] = []
        self._clock = Stopwatch()

    def _on_rollout_start(self) -> None:
        self._clock = Stopwatch().start()

    def _on_rollout_end(self) -> None:
        self._clock.stop()
        self.collect.append(self._clock.seconds)

    def _on_step(self) -> bool:
        return True


def _per_step(model: Any, n_envs: int, calls: int = 200) -> dict[str, float]:
    """CPU µs per vector step of the parts of PPO's collection loop, after training.

    ``policy``: the forward pass on N observations (``obs_as_tensor`` and
    ``policy(obs)`` under ``no_grad``, as ``collect_rollouts`` does);
    ``env_step``: the VecEnv's step; ``vec_normalize``: what VecNormalize adds to it.
    """
    import torch
    from stable_baselines3.common.utils import obs_as_tensor

    env = model.get_env()
    inner = env.venv if hasattr(env, "venv") else env
    obs = env.reset()
    actions = np.zeros((n_envs, 1), dtype=np.float32)

    def cpu_us(call: Callable[[], Any]) -> float:
        call()
        with Stopwatch() as clock:
            for _ in range(calls):
                call()
        return 1e6 * clock.cpu / calls

    with torch.no_grad():
        policy = cpu_us(lambda: model.policy(obs_as_tensor(obs, model.device)))
    wrapped, bare = cpu_us(lambda: env.step(actions)), cpu_us(lambda: inner.step(actions))
    return {"policy": policy, "env_step": bare, "vec_normalize": wrapped - bare}


def ppo_rates(
    env_id: str = "FurutaHold-v0",
    n_envs: int = 16,
    rollouts: int = 3,
    n_steps: int | None = None,
    torch_threads: int = 1,
    seed: int = 0,
    kinds: tuple[str, ...] = ("dummy", "native"),
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """PPO's collection and training steps/s on each kind of VecEnv.

    Parameters
    ----------
    env_id : str
        Environment (its entry of ``agents/hyperparams/ppo.yml`` is used).
    n_envs : int
        N, the same for every kind.
    rollouts : int
        Rollouts counted per kind (after one warm-up rollout each).
    n_steps : int, optional
        Steps per env and rollout (default: the file's, 256); ``batch_size``
        is capped at ``n_steps * n_envs``.
    torch_threads : int
        ``torch.set_num_threads`` during the measurement (restored after).

    Returns
    -------
    dict
        ``{"hyperparams": {...}, "torch_threads": int, "rollout_env_steps": int,
        kind: {"collect": summary, "train": summary, "collect_s": [...],
        "update_s": [...], "per_step_us": {...}}}``: rates in env-steps/s
        (``train`` counts collection and update), ``(wall, CPU)`` seconds per
        counted rollout, and the CPU µs per vector step of the policy's forward
        pass, of ``env.step`` and of VecNormalize (measured after training).
    """
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.hyperparams import resolve

    overrides = {"n_envs": n_envs}
    if n_steps is not None:
        overrides["n_steps"] = n_steps
    hp = resolve("ppo", env_id, overrides=overrides)
    kwargs = dict(hp.algo_kwargs)
    steps_per_env = kwargs.get("n_steps", 2048)
    kwargs["batch_size"] = min(kwargs.get("batch_size", 64), steps_per_env * n_envs)
    rollout = steps_per_env * n_envs

    threads = torch.get_num_threads()
    torch.set_num_threads(torch_threads)
    try:
        spent: dict[str, list[tuple[float, float]]]
        models, timers, spent = {}, {}, {}
        for kind in kinds:
            env = make_vec_env_of(kind, env_id, n_envs, seed)
            if hp.normalize is not None:
                env = VecNormalize(env, **hp.normalize)
            models[kind] = PPO(env=env, seed=seed, device="cpu", verbose=0, **kwargs)
            timers[kind] = _RolloutTimer()
            spent[kind] = []
        for r in range(rollouts + 1):
            for kind in kinds:
                if progress is not None:
                    label = "warm-up" if r == 0 else f"{r}/{rollouts}"
                    progress(f"PPO on {kind} VecEnv, N={n_envs}, rollout {label}")
                with Stopwatch() as clock:
                    models[kind].learn(rollout, callback=timers[kind], reset_num_timesteps=False)
                spent[kind].append(clock.seconds)
        out: dict[str, Any] = {
            "hyperparams": {
                "source": hp.source,
                "n_steps": steps_per_env,
                "batch_size": kwargs["batch_size"],
                "n_epochs": kwargs.get("n_epochs", 10),
                "normalize": hp.normalize,
            },
            "torch_threads": torch_threads,
            "rollout_env_steps": rollout,
        }
        for kind in kinds:
            out[kind] = {"per_step_us": _per_step(models[kind], n_envs)}
            collect = timers[kind].collect[1:]
            total = spent[kind][1:]
            update = [(t[0] - c[0], t[1] - c[1]) for t, c in zip(total, collect, strict=True)]
            out[kind].update(
                collect=summary(collect, rollout),
                train=summary(total, rollout),
                collect_s=collect,
                update_s=update,
            )
            env = models[kind].env
            assert env is not None  # (made with one)
            env.close()
        return out
    finally:
        torch.set_num_threads(threads)
