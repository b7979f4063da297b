"""The files of a training run, written atomically, and their metadata.

A run directory (``furuta train --out DIR``) holds::

    DIR/
      policy.json          the policy in the safe format (:mod:`agents.policy_format`):
      policy.pt            architecture, spaces, normalization as JSON; weights as tensors
      model.zip            SB3's archive of the same model (pickles: only --resume reads it)
      vecnormalize.pkl     its VecNormalize statistics (a pickle: only --resume reads it)
      metadata.json        what produced it (see :data:`METADATA_KEYS`) and the SHA-256
                           of every file above; written last
      hyperparams.yml      the entry used, in rl-baselines3-zoo's format
      evaluations.json     every periodic evaluation (the project's metrics)
      best/                the best evaluated model (model.zip, vecnormalize.pkl, metadata.json)
      checkpoints/<N>/     periodic checkpoints after N env steps, the newest with the
                           replay buffer (off-policy algorithms); --resume starts there.
                           Each is written whole in checkpoints/.<N>.furuta-<pid>-<token>.tmp/,
                           then renamed
      .lock                while training: the writer's pid and host (furuta_gym.runinfo)
      tb/                  TensorBoard logs

Every directory holding a ``metadata.json`` and the safe policy files loads
with :func:`agents.load_policy`, which never unpickles. Each file is written
to a temporary file and renamed over its target, and ``metadata.json`` is
renamed last with the hashes of the others (``sha256``): a snapshot is one
generation, and a load that finds files of another generation beside it (an
interrupted save) refuses them (:func:`check_files`).
"""

from __future__ import annotations

import pickle
import shutil
from pathlib import Path
from typing import Any

from agents.errors import RunError
from agents.policy_format import POLICY_JSON, POLICY_WEIGHTS, sha256, write_policy
from furuta_gym.runinfo import atomic_open, atomic_write_json
from furuta_gym.safeio import InputError, load_json, read_text, short

__all__ = [
    "BEST_DIR",
    "CHECKPOINT_DIR",
    "METADATA",
    "METADATA_KEYS",
    "MODEL",
    "OPTIONAL_METADATA_KEYS",
    "REPLAY_BUFFER",
    "SCHEMA",
    "VECNORMALIZE",
    "RunError",
    "check_files",
    "checkpoints",
    "clear_run",
    "export_policy",
    "latest_checkpoint",
    "prune_checkpoints",
    "read_metadata",
    "save_snapshot",
    "snapshots",
]

MODEL = "model.zip"
VECNORMALIZE = "vecnormalize.pkl"
REPLAY_BUFFER = "replay_buffer.pkl"
METADATA = "metadata.json"
BEST_DIR = "best"
CHECKPOINT_DIR = "checkpoints"
SCHEMA = "furuta-gym/agent-run/1"

#: The keys every metadata.json has (the schema ``furuta-gym/agent-run/1``):
METADATA_KEYS = {
    "schema": "the schema name, " + SCHEMA,
    "status": "running | interrupted | complete | checkpoint | best",
    "algorithm": "ppo, sac, td3, a2c or ddpg",
    "env_id": "the registered env id",
    "env_kwargs": "the env options the agent trained with",
    "control": "{'dt': control period s, 'torque_limit': N·m} of that env",
    "residual": "null, or the base controller ('hinf') the policy's action is added to",
    "hyperparams": "the hyperparameter entry as written (rl-baselines3-zoo format)",
    "hyperparams_source": "file#key it came from (the file relative to the project)",
    "n_envs": "parallel environments",
    "normalize": "VecNormalize options, or null without normalization",
    "seed": "the training seed",
    "timesteps": "the training budget, env steps",
    "timesteps_done": "env steps trained when this snapshot was taken",
    "wall_time_s": "training wall time so far (all sessions of the run), s",
    "steps_per_s": "timesteps_done / wall_time_s",
    "files": "{'model': 'model.zip', 'vecnormalize': 'vecnormalize.pkl' or null, "
    "'policy': 'policy.json', 'weights': 'policy.pt'}",
    "sha256": "{file name: SHA-256} of every file of the snapshot, checked on load",
    "provenance": "package versions, python, platform, git commit (furuta_gym.runinfo)",
    "created": "UTC time the run started",
    "updated": "UTC time of this snapshot",
}
#: Keys newer runs add (older runs lack them; read_metadata does not require them):
OPTIONAL_METADATA_KEYS = {
    "command": "the portable `furuta train ...` command line that repeats the run "
    "(agents.train.train_command; `furuta reproduce --agent` runs it)",
    "kernel_pins": "{'pinned': bool, 'variables': {name: value}, 'torch_cpu_capability': str}: "
    "the CPU-kernel pins the run trained under (furuta_gym.determinism)",
}


def save_snapshot(
    directory: Path,
    model: Any,
    vecnormalize: Any,
    metadata: dict[str, Any],
    *,
    replay_buffer: bool = False,
) -> Path:
    """Write model.zip, vecnormalize.pkl (if any), the replay buffer (if asked), then metadata.

    Parameters
    ----------
    directory : Path
        Created if needed.
    model : stable_baselines3 BaseAlgorithm
    vecnormalize : VecNormalize or None
    metadata : dict
        Written last, with ``files`` filled in.
    replay_buffer : bool
        Also save the replay buffer of an off-policy model.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    from agents.privileged import saved_actor

    # (a privileged critic's actor alone, on the standard observation)
    policy, normalization, kwargs = saved_actor(model.policy, vecnormalize, model.policy_kwargs)
    hashes = write_policy(directory, metadata["algorithm"], policy, normalization, kwargs)
    with atomic_open(directory / MODEL, "wb") as f:
        model.save(f)
    if vecnormalize is not None:
        with atomic_open(directory / VECNORMALIZE, "wb") as f:
            pickle.dump(vecnormalize, f, protocol=pickle.HIGHEST_PROTOCOL)
    else:
        (directory / VECNORMALIZE).unlink(missing_ok=True)
    if replay_buffer and getattr(model, "replay_buffer", None) is not None:
        with atomic_open(directory / REPLAY_BUFFER, "wb") as f:
            model.save_replay_buffer(f)
    files = {
        "model": MODEL,
        "vecnormalize": VECNORMALIZE if vecnormalize is not None else None,
        "policy": POLICY_JSON,
        "weights": POLICY_WEIGHTS,
    }
    if replay_buffer and (directory / REPLAY_BUFFER).exists():
        files["replay_buffer"] = REPLAY_BUFFER
    for name in (MODEL, files["vecnormalize"], files.get("replay_buffer")):
        if name is not None:
            hashes[name] = sha256(directory / name)
    atomic_write_json(directory / METADATA, {**metadata, "files": files, "sha256": hashes})
    return directory


def check_files(directory: Path, meta: dict[str, Any], names: tuple[str, ...]) -> None:
    """Check that the files ``names`` of a snapshot are the ones its metadata.json lists.

    Raises
    ------
    RunError
        A file is missing or differs from the hash in metadata.json: the
        snapshot mixes two saves (interrupted), or was edited.
    """
    directory = Path(directory)
    hashes = meta.get("sha256")
    if not isinstance(hashes, dict):
        raise RunError(f"malformed {directory / METADATA}: no 'sha256' of its files")
    for name in names:
        path = directory / name
        if not path.is_file():
            there = path.exists() or path.is_symlink()
            raise RunError(
                f"{path} is not a regular file" if there else f"{directory} has no {name}"
            )
        if hashes.get(name) != sha256(path):
            raise RunError(
                f"{path} is not the file {METADATA} describes (its SHA-256 differs): "
                "an interrupted save mixed two snapshots, or the file was changed"
            )


def read_metadata(directory: Path) -> dict[str, Any]:
    """The metadata.json of a run or snapshot directory, checked against the schema.

    Raises
    ------
    RunError
        The directory or its metadata.json is missing, not JSON, or lacks keys.
    """
    directory = Path(directory)
    if not directory.exists():
        raise RunError(f"no trained run at {directory}: it does not exist")
    if not directory.is_dir():
        raise RunError(f"{directory} is not a run directory")
    path = directory / METADATA
    try:
        meta = load_json(read_text(path, what="metadata file"), f"malformed {path}")
    except FileNotFoundError:
        raise RunError(_no_metadata(directory)) from None
    except InputError as exc:
        raise RunError(str(exc)) from None
    if not isinstance(meta, dict):
        raise RunError(f"malformed {path}: expected a JSON object, got {type(meta).__name__}")
    # (runs saved before the safe policy format lack the hashes: load_policy explains)
    missing = sorted(set(METADATA_KEYS) - set(meta) - {"sha256"})
    if missing:
        raise RunError(f"malformed {path}: missing {', '.join(missing)}")
    if meta["schema"] != SCHEMA:
        raise RunError(
            f"{path} has schema {short(meta['schema'])}; this version reads {short(SCHEMA)}"
        )
    for key, types, kind in _METADATA_TYPES:
        if key in meta and not isinstance(meta[key], types):
            raise RunError(
                f"malformed {path}: key {short(key)} must be {kind}, got {short(meta[key])}"
            )
    return meta


#: (key, accepted types, wording) of the metadata.json keys a reader relies on
_METADATA_TYPES = (
    ("algorithm", str, "a string"),
    ("env_id", str, "a string"),
    ("env_kwargs", dict, "an object"),
    ("control", dict, "an object"),
    ("observation", (dict, type(None)), "an object or null"),
    ("residual", (str, type(None)), "a string or null"),
    ("normalize", (dict, bool, type(None)), "an object, a boolean or null"),
    ("files", dict, "an object"),
    ("sha256", dict, "an object"),
)


def _no_metadata(directory: Path) -> str:
    """Why a directory has no metadata.json: training now, killed, or not a run at all."""
    import socket

    from furuta_gym.runinfo import LOCK_FILE, _alive

    latest = latest_checkpoint(directory)
    lock = directory / LOCK_FILE
    if lock.is_file():
        try:
            holder = load_json(read_text(lock, 4096, "lock file"), lock)
            who = f" (pid {short(holder['pid'])} on {short(holder['host'])})"
            dead = holder["host"] == socket.gethostname() and not _alive(holder["pid"])
        except (OSError, InputError, KeyError, TypeError):
            who, dead = "", False
        if dead:  # killed (SIGKILL, a crash) while training: its lock was left behind
            resume = (
                f"last checkpoint at {latest.name} steps: load {latest}, or continue with: "
                f"furuta train --resume {directory}"
                if latest is not None
                else "no snapshot was saved: train it again with --overwrite"
            )
            return f"{directory}: its trainer{who} is not running (killed?); {resume}"
        if latest is None:
            return f"{directory} is still training{who}: no snapshot yet"
        return (
            f"{directory} is still training{who}: its newest checkpoint is {latest} "
            f"({latest.name} steps)"
        )
    if latest is not None:
        return (
            f"{directory}: run interrupted, last checkpoint at {latest.name} steps: load {latest}, "
            f"or continue with: furuta train --resume {directory}"
        )
    return f"{directory} has no {METADATA}: not a furuta train run"


def checkpoints(run_dir: Path) -> list[Path]:
    """Complete checkpoint directories of a run (with metadata), oldest first."""
    root = Path(run_dir) / CHECKPOINT_DIR
    found = []
    if root.is_dir():
        for d in root.iterdir():
            if d.is_dir() and d.name.isdigit() and (d / METADATA).exists() and (d / MODEL).exists():
                found.append(d)
    return sorted(found, key=lambda d: int(d.name))


def latest_checkpoint(run_dir: Path) -> Path | None:
    """The newest complete checkpoint of a run, or None."""
    found = checkpoints(run_dir)
    return found[-1] if found else None


def prune_checkpoints(run_dir: Path, keep_last_buffer: bool = True) -> None:
    """Delete the replay buffers of all but the newest checkpoint (they are large)."""
    found = checkpoints(run_dir)
    for d in found[:-1] if keep_last_buffer else found:
        (d / REPLAY_BUFFER).unlink(missing_ok=True)


def clear_run(run_dir: Path) -> None:
    """Remove the files a previous run left in ``run_dir`` (only the ones train writes)."""
    run_dir = Path(run_dir)
    names = (MODEL, VECNORMALIZE, POLICY_JSON, POLICY_WEIGHTS, METADATA)
    for name in (*names, "hyperparams.yml", "evaluations.json"):
        (run_dir / name).unlink(missing_ok=True)
    for name in (BEST_DIR, CHECKPOINT_DIR, "tb"):
        if (run_dir / name).is_dir():
            shutil.rmtree(run_dir / name)


def snapshots(run_dir: Path) -> list[Path]:
    """The snapshot directories of a run: itself, ``best/`` and every checkpoint (those present)."""
    run_dir = Path(run_dir)
    found = [d for d in (run_dir, run_dir / BEST_DIR) if (d / METADATA).is_file()]
    return found + checkpoints(run_dir)


def export_policy(directory: Path) -> Path:
    """Write the safe policy files of a snapshot from its SB3 files. **Unpickles them.**

    For runs saved before the safe format (or whose safe files were lost):
    model.zip and vecnormalize.pkl are loaded with SB3 (which runs the
    pickles they hold: only for runs you trust), then policy.json,
    policy.pt and the hashes in metadata.json are written.

    Raises
    ------
    RunError
        The directory is not a snapshot or its SB3 files do not load.
    """
    import warnings

    from agents.hyperparams import ALGOS, algo_class

    directory = Path(directory)
    meta = read_metadata(directory)
    algo = meta["algorithm"]
    if algo not in ALGOS:
        raise RunError(f"{directory / METADATA}: unknown algorithm {short(algo)}")
    cls = algo_class(algo)
    if not (directory / MODEL).is_file():
        raise RunError(f"{directory} has no {MODEL}")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model = cls.load(directory / MODEL, device="cpu")
        normalizer = None
        if meta["normalize"]:
            with open(directory / VECNORMALIZE, "rb") as f:
                normalizer = pickle.load(f)
    except Exception as exc:  # a damaged or foreign archive
        detail = str(exc).splitlines()[0] if str(exc) else ""
        raise RunError(f"cannot convert {directory}: {type(exc).__name__}: {detail}") from None
    from agents.privileged import saved_actor

    policy, normalization, kwargs = saved_actor(model.policy, normalizer, model.policy_kwargs)
    hashes = write_policy(directory, algo, policy, normalization, kwargs)
    files = {**meta.get("files", {}), "policy": POLICY_JSON, "weights": POLICY_WEIGHTS}
    for name in (MODEL, files.get("vecnormalize"), files.get("replay_buffer")):
        if name and (directory / name).is_file():
            hashes[name] = sha256(directory / name)
    atomic_write_json(directory / METADATA, {**meta, "files": files, "sha256": hashes})
    return directory
