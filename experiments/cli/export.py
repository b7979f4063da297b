"""Export a policy: as an ONNX graph (--onnx), or convert a trusted older run.

furuta export-policy SOURCE --onnx FILE writes SOURCE -- a shipped agent by
name (its first seed) or a seed directory, a trained run's directory (or a
snapshot in it), or a baseline by name (lqr, lqg, hinf, hinf-pole, swingup...)
-- as one ONNX graph from the env's raw observation (and, for a policy with
memory, a float64 `state`, all zeros after a reset) to the env's action (and
the next state); see agents.onnx_export. It runs with onnxruntime alone.
A policy the export does not cover exits 1 naming why.

Without --onnx, furuta export-policy DIR converts a run saved without the safe
policy files. Evaluation (rollout, evaluate, play, compare, --replay) reads
only the safe policy files, policy.json and policy.pt (agents.policy_format),
and never unpickles. Runs saved by an older furuta-gym lack them. This loads
the run's model.zip and vecnormalize.pkl with Stable-Baselines3 -- which
UNPICKLES them, running any code they hold: use it only on runs you trust --
and writes the safe files beside them, for the run, its best/ and every
checkpoint. It first prints what it will unpickle, then asks; --yes skips the
question, and without a terminal on stdin it refuses unless given --yes.

Examples:
  furuta export-policy ppo-residual-lqr --onnx ppo-residual-lqr.onnx
  furuta export-policy lqg --onnx lqg.onnx --env FurutaHold-v0
  furuta export-policy --yes runs/ppo-FurutaHold-v0-seed0
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

HELP = "export a policy as ONNX (--onnx), or write the safe files of a trusted older run"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``furuta export-policy`` to ``parser``."""
    from experiments.cli.common import add_env_arguments

    parser.add_argument(
        "source",
        metavar="SOURCE",
        help="with --onnx: a shipped agent, run directory or baseline; "
        "without: the run directory (or one snapshot in it) to convert",
    )
    parser.add_argument("--onnx", metavar="FILE", help="write SOURCE as an ONNX graph to FILE")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing FILE")
    parser.add_argument(
        "--yes",
        action="store_true",
        help="without --onnx: unpickle without asking (needed when stdin is not a terminal)",
    )
    add_env_arguments(parser, from_run=True)
    for action in parser._actions:
        if action.dest == "env":
            action.help = (
                "with --onnx: the env the policy is exported for (default: the env SOURCE "
                "trained on, FurutaSwingUp-v0 for swingup, else FurutaNav-v0)"
            )


def run(args: argparse.Namespace) -> int:
    """Run ``furuta export-policy`` with the parsed ``args``; return the exit status."""
    from experiments.errors import UsageError

    if args.onnx is not None:
        return _export_onnx(args)
    if args.overwrite or args.env is not None or args.env_kwargs:
        raise UsageError("--overwrite, --env and --env-kwargs go with --onnx FILE")
    return _convert(Path(args.source), args.yes)


def _convert(directory: Path, yes: bool) -> int:
    import sys

    from agents import RunError
    from agents.rundir import export_policy, snapshots
    from experiments.errors import UsageError

    try:
        found = snapshots(directory) if directory.is_dir() else []
        if not found:
            raise UsageError(f"{directory}: no snapshot (metadata.json) to convert")
        print(
            f"furuta export-policy: will unpickle model.zip and vecnormalize.pkl of "
            f"{len(found)} snapshot(s) in {directory}: this runs any code those files hold",
            file=sys.stderr,
        )
        if not yes:
            if not sys.stdin.isatty():
                raise UsageError("stdin is not a terminal: pass --yes to unpickle a run you trust")
            if input("continue? [y/N] ").strip().lower() not in ("y", "yes"):
                print("furuta export-policy: nothing converted", file=sys.stderr)
                return 1
        for snapshot in found:
            export_policy(snapshot)
            print(f"wrote {snapshot / 'policy.json'}")
    except RunError as exc:
        raise UsageError(str(exc)) from None
    return 0


def _check_output(path: Path, overwrite: bool) -> None:
    import tempfile

    from experiments.errors import UsageError

    if path.is_dir():
        raise UsageError(f"--onnx {path}: it is a directory")
    if path.exists() and not overwrite:
        raise UsageError(f"--onnx {path} exists; pass --overwrite to replace it")
    parent = path.parent
    if not parent.is_dir():
        raise UsageError(f"--onnx {path}: no directory {parent}")
    try:  # (os.access says yes to root everywhere, even on a read-only file system)
        with tempfile.TemporaryFile(dir=parent):
            pass
    except OSError as exc:
        raise UsageError(f"--onnx {path}: cannot write in {parent} ({exc.strerror})") from None


def _source(name: str) -> tuple[Path | None, str]:
    """(the run snapshot of SOURCE or None for a baseline, a description)."""
    from agents.pretrained import shipped
    from experiments.errors import UsageError
    from experiments.run.policies import BASELINES

    if name in BASELINES:
        return None, f"baseline {name}"
    agents = shipped()
    if name in agents:
        path = agents[name][0]
        return path, f"shipped agent {name} ({path.name})"
    path = Path(name)
    if path.is_file() and path.name in ("policy.json", "model.zip"):
        path = path.parent
    if path.is_dir():
        from agents.pretrained import PRETRAINED_DIR

        if path.resolve().parent == PRETRAINED_DIR.resolve():
            return path, f"shipped agent seed {path.name}"
        return path, f"run {path}"
    raise UsageError(
        f"unknown SOURCE {name!r}: not a baseline ({', '.join(BASELINES)}), a shipped "
        f"agent ({', '.join(agents) or 'none'}) nor an existing run directory"
    )


def _export_onnx(args: argparse.Namespace) -> int:
    import sys

    from agents import RunError
    from agents.onnx_export import ExportError, controller_sha256, export_onnx
    from agents.rundir import read_metadata
    from experiments.cli.common import make_env, parse_env_kwargs
    from experiments.errors import UsageError
    from experiments.run.policies import DEFAULT_ENV, make_policy
    from furuta_gym.envinfo import config_of
    from furuta_gym.observation import OBSERVATION_OPTIONS
    from furuta_gym.runinfo import sha256

    out = Path(args.onnx)
    _check_output(out, args.overwrite)
    try:
        import onnx  # noqa: F401
    except ImportError:
        print(
            "furuta export-policy: error: --onnx needs onnx (the deploy extra: "
            "pip install 'furuta-gym[deploy]')",
            file=sys.stderr,
        )
        return 1
    snapshot, described = _source(args.source)
    env_kwargs: dict[str, Any] = parse_env_kwargs(args.env_kwargs)
    meta: dict[str, Any] = {}
    try:
        if snapshot is not None:
            meta = read_metadata(snapshot)
    except RunError as exc:
        raise UsageError(str(exc)) from None
    env_id = args.env
    if env_id is None:
        env_id = meta.get("env_id") or (
            "FurutaSwingUp-v0" if args.source == "swingup" else DEFAULT_ENV
        )
        if meta and not args.env_kwargs:  # the training env's, its sensors raw (the graph
            # builds the agent's observation itself)
            trained = meta.get("env_kwargs") or {}
            env_kwargs = {k: v for k, v in trained.items() if k not in OBSERVATION_OPTIONS}
    env = make_env(env_id, env_kwargs)
    try:
        try:
            policy = make_policy(str(snapshot) if snapshot is not None else args.source, env)
        except (RunError, TypeError, ValueError) as exc:
            raise UsageError(str(exc)) from None
        config = config_of(env)
        try:
            if snapshot is None:
                digest, files = controller_sha256(policy), None
            else:
                names = ("policy.json", "policy.pt", "metadata.json")
                files = {f: sha256(snapshot / f) for f in names}
                digest = files["policy.json"]
            metadata: dict[str, Any] = {
                "source": described,
                "source_sha256": digest,
                "env_id": env_id,
                "env_options": env_kwargs,
                "control_period_s": config.dt,
                "torque_limit_nm": config.torque_limit,
            }
            if files is not None:
                metadata["source_files_sha256"] = files
            props = export_onnx(
                policy, out, metadata=metadata, raw_size=env.observation_space.shape[0]
            )
        except ExportError as exc:
            print(f"furuta export-policy: error: {exc}", file=sys.stderr)
            return 1
    finally:
        env.close()
    memory = "memoryless" if props["state_reset"].startswith("no state") else "with memory"
    print(f"wrote {out} ({described} on {env_id}, {memory})")
    return 0
