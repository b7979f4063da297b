"""``python -m agents RUN_DIR|hinf``: evaluate a trained run (or the H∞ baseline).

Runs ``--episodes`` seeded episodes (seeds ``--seed`` onwards, 1000 by default, disjoint
from the training and periodic-evaluation seeds) with :func:`agents.evaluation.evaluate`
and prints the falls and the mean metrics. The figures of the training page
(docs/site/training.md) come from it.
"""

from __future__ import annotations

from agents.errors import RunError
from agents.evaluation import evaluate, summarize
from agents.policy import load_policy
from furuta_gym.policy import Policy


def main(argv: list[str] | None = None) -> int:
    """``python -m agents RUN_DIR|hinf [--episodes N] [--seed S]``: mean metrics."""
    import argparse

    from furuta_gym.determinism import apply

    apply()  # CPU-independent torch kernels, as every furuta command (before torch runs)

    parser = argparse.ArgumentParser(
        prog="python -m agents",
        description="Evaluate a trained run (or the H∞ baseline) on seeded episodes.",
    )
    parser.add_argument("policy", help="a run directory, or 'hinf' for the baseline")
    parser.add_argument("--env", default=None, help="env id (default: the run's, or Hold)")
    parser.add_argument("--episodes", type=int, default=10, help="episodes (default 10)")
    parser.add_argument("--seed", type=int, default=1000, help="first episode seed (default 1000)")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error("--episodes must be positive")
    if args.policy == "hinf":
        from baselines.controllers import HInfObserverController

        env_id, env_kwargs = args.env or "FurutaHold-v0", {}
        policy: Policy = HInfObserverController()
    else:
        try:
            loaded = load_policy(args.policy)
        except RunError as exc:
            parser.error(str(exc))
        env_id = args.env or loaded.metadata["env_id"]
        env_kwargs = loaded.metadata["env_kwargs"]
        policy = loaded
    episodes = evaluate(policy, env_id, env_kwargs, n_episodes=args.episodes, seed=args.seed)
    summary = summarize(episodes)
    rms = ", ".join(f"{e['rms_theta2']:.3f}" for e in episodes)
    print(f"{args.policy} on {env_id}, seeds {args.seed}..{args.seed + args.episodes - 1}")
    print(f"  falls {summary['falls']:.0f}/{args.episodes}")
    print(f"  mean rms_theta2 {summary['rms_theta2']:.4f} deg  (per episode: {rms})")
    for name in ("max_theta2", "uptime", "rms_torque", "saturation", "smoothness", "return"):
        print(f"  mean {name} {summary[name]:.4g}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
