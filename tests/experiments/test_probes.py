"""Hostile inputs to the ``furuta`` CLI (issue 28): one line, the documented exit code, no
traceback, bounded time and memory, and nothing touched outside the output directory.

Each :class:`Probe` runs ``sys.executable -m experiments.cli ARGS`` in a subprocess whose
working directory is a fresh folder, with an address-space cap (``RLIMIT_AS``) and a
wall-time cap. The probes run concurrently in a thread pool (one module-scoped fixture), and
one test per probe checks its result. Append entries to :data:`PROBES` for new inputs:
``args`` may hold ``{d}``, the probe's folder (inputs are made there by ``setup``), and
``{pre}``, the shipped pretrained runs; ``{d}/out`` is the only place allowed to change.
"""

from __future__ import annotations

import hashlib
import json
import os
import resource
import shutil
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PRE = REPO / "agents" / "pretrained"
MEMORY_CAP = 2 * 2**30  # bytes of address space per probe (torch and SB3 map 0.8 GB at import)
TIME_CAP = float(
    os.environ.get("PROBE_TIME_CAP", 60)
)  # s of wall time per probe (a hang would be cut here, and fail)
WORKERS = 2


@dataclass(frozen=True)
class Probe:
    """One hostile input: the CLI arguments, the exit status docs/site/files.md documents, an
    optional ``setup(folder)`` that makes the input files, and a text the error must hold."""

    id: str
    args: tuple[str, ...]
    exit_code: int
    setup: Callable[[Path], None] | None = None
    says: str = ""
    stdin: str | None = field(default="")


# ------------------------------------------------------------------------- input makers
def _write(name: str, text: str) -> Callable[[Path], None]:
    def setup(d: Path) -> None:
        (d / name).write_text(text)

    return setup


def _laughs(depth: int = 9, width: int = 9) -> str:
    """A billion-laughs YAML flow list: its last item expands to width**depth strings."""
    items = [f"&l0 [{', '.join(['lol'] * width)}]"]
    for i in range(1, depth):
        items.append(f"&l{i} [{', '.join([f'*l{i - 1}'] * width)}]")
    return f"[{', '.join(items)}]"


def _bomb_scenario(key: str) -> Callable[[Path], None]:
    """A scenario file with a billion laughs under ``episodes`` or ``options.params``."""
    if key == "episodes":
        body = f"episodes: {_laughs()}\n"
    else:
        body = f"episodes: 1\noptions:\n  params: {_laughs()}\n"
    return _write("s.yaml", f"name: bomb\nenv_id: FurutaHold-v0\nseed: 0\n{body}")


def _bomb_hyperparams(d: Path) -> None:
    (d / "h.yml").write_text(f"FurutaHold-v0:\n  n_timesteps: 64\n  policy_kwargs: {_laughs()}\n")


def _deep_yaml(name: str, depth: int) -> Callable[[Path], None]:
    return _write(name, "[" * depth + "]" * depth + "\n")


def _copy_run(src: str = "ppo-residual-lqr-seed0") -> Callable[[Path], None]:
    def setup(d: Path) -> None:
        shutil.copytree(PRE / src, d / "run")

    return setup


def _rehash(run: Path) -> None:
    """Make metadata.json's hashes agree with the (edited) policy files."""
    meta = json.loads((run / "metadata.json").read_text())
    for name in ("policy.json", "policy.pt"):
        meta["sha256"][name] = hashlib.sha256((run / name).read_bytes()).hexdigest()
    (run / "metadata.json").write_text(json.dumps(meta))


def _edit_run(
    policy: Callable[[dict], None] | None = None,
    meta: Callable[[dict], None] | None = None,
    src: str = "ppo-residual-lqr-seed0",
) -> Callable[[Path], None]:
    def setup(d: Path) -> None:
        _copy_run(src)(d)
        run = d / "run"
        for name, edit in (("policy.json", policy), ("metadata.json", meta)):
            if edit is not None:
                data = json.loads((run / name).read_text())
                edit(data)
                (run / name).write_text(json.dumps(data))
        _rehash(run)

    return setup


def _set(key: str, value: object) -> Callable[[dict], None]:
    def edit(data: dict) -> None:
        target = data
        *parents, last = key.split(".")
        for part in parents:
            target = target[part]
        target[last] = value

    return edit


def _replace_file(name: str, make: Callable[[Path], None]) -> Callable[[Path], None]:
    def setup(d: Path) -> None:
        _copy_run()(d)
        (d / "run" / name).unlink()
        make(d / "run" / name)

    return setup


def _deep_json(name: str, depth: int) -> Callable[[Path], None]:
    def setup(d: Path) -> None:
        _replace_file(name, lambda p: p.write_text("[" * depth + "]" * depth))(d)
        if name != "metadata.json":
            _rehash(d / "run")

    return setup


def _bad_journal(d: Path) -> None:
    (d / "t.journal").write_text('{"op_code": 0, "worker_id": "x"\nnot json at all\n')


def _dead_lock(d: Path) -> None:
    """A run whose trainer was SIGKILLed before its first snapshot: a lock of a dead pid."""
    (d / "run").mkdir()
    (d / "run" / ".lock").write_text(json.dumps({"pid": 2**22 + 12345, "host": os.uname()[1]}))


ROLLOUT = ("rollout", "--steps", "5", "--policy")


def _bad_run(name: str, setup: Callable[[Path], None], says: str) -> Probe:
    """A rollout of the run folder ``{d}/run`` that ``setup`` damaged: exit 2, naming ``says``."""
    return Probe(name, (*ROLLOUT, "{d}/run"), 2, setup, says=says)


EVAL = ("evaluate", "--episodes", "1", "--no-progress", "--out", "{d}/out")
TUNE = ("tune", "--algo", "ppo", "--env", "FurutaHold-v0", "--trials", "1", "--no-progress-bar")
TUNE = (*TUNE, "--storage", "{d}/t.journal", "--out", "{d}/out/best.yml")
TRAIN = ("train", "--algo", "ppo", "--env", "FurutaHold-v0", "--timesteps", "64")
TRAIN_OUT = (*TRAIN, "--out", "{d}/out", "--no-progress-bar", "--no-tensorboard")

PROBES: list[Probe] = [
    # --- item 5: YAML alias bombs
    Probe(
        "bomb-episodes",
        (*EVAL, "--policy", "zero", "--scenario-file", "{d}/s.yaml"),
        2,
        _bomb_scenario("episodes"),
        says="s.yaml",
    ),
    Probe(
        "bomb-params",
        (*EVAL, "--policy", "zero", "--scenario-file", "{d}/s.yaml"),
        2,
        _bomb_scenario("params"),
        says="s.yaml",
    ),
    Probe(
        "bomb-hyperparams",
        (*TRAIN_OUT, "--hyperparams", "{d}/h.yml"),
        2,
        _bomb_hyperparams,
        says="h.yml",
    ),
    # --- item 6: policy folders
    _bad_run(
        "metadata-fifo", _replace_file("metadata.json", lambda p: os.mkfifo(p)), "metadata.json"
    ),
    _bad_run(
        "metadata-dev-zero",
        _replace_file("metadata.json", lambda p: p.symlink_to("/dev/zero")),
        "metadata.json",
    ),
    _bad_run(
        "policy-json-dev-zero",
        _replace_file("policy.json", lambda p: p.symlink_to("/dev/zero")),
        "policy.json is not a regular file",
    ),
    _bad_run(
        "weights-fifo",
        _replace_file("policy.pt", lambda p: os.mkfifo(p)),
        "policy.pt is not a regular file",
    ),
    _bad_run(
        "net-arch-huge",
        _edit_run(policy=_set("policy_kwargs.net_arch", [16000, 16000])),
        "net_arch",
    ),
    # --- tracebacks: scenario files
    Probe(
        "scenario-env-id-list",
        (*EVAL, "--policy", "zero", "--scenario-file", "{d}/s.yaml"),
        2,
        _write("s.yaml", "name: x\nenv_id: [FurutaHold-v0]\nepisodes: 1\nseed: 0\n"),
        says="env_id",
    ),
    Probe(
        "scenario-deep-5000",
        (*EVAL, "--policy", "zero", "--scenario-file", "{d}/s.yaml"),
        2,
        _deep_yaml("s.yaml", 5000),
        says="s.yaml",
    ),
    Probe(
        "scenario-deep-100000",
        (*EVAL, "--policy", "zero", "--scenario-file", "{d}/s.yaml"),
        2,
        _deep_yaml("s.yaml", 100_000),
        says="s.yaml",
    ),
    Probe(
        "scenario-dev-zero",
        (*EVAL, "--policy", "zero", "--scenario-file", "/dev/zero"),
        2,
        says="/dev/zero",
    ),
    Probe(
        "scenario-not-utf8",
        (*EVAL, "--policy", "zero", "--scenario-file", "{d}/s.yaml"),
        2,
        lambda d: (d / "s.yaml").write_bytes(b"name: \xff\xfe\n"),
        says="s.yaml",
    ),
    # --- tracebacks: hyperparameter files
    Probe(
        "hyperparams-deep-5000",
        (*TRAIN_OUT, "--hyperparams", "{d}/h.yml"),
        2,
        _write("h.yml", "FurutaHold-v0: " + "[" * 5000 + "]" * 5000 + "\n"),
        says="h.yml",
    ),
    Probe(
        "hyperparams-deep-100000",
        (*TRAIN_OUT, "--hyperparams", "{d}/h.yml"),
        2,
        _deep_yaml("h.yml", 100_000),
        says="h.yml",
    ),
    Probe("hyperparams-dev-zero", (*TRAIN_OUT, "--hyperparams", "/dev/zero"), 2, says="/dev/zero"),
    # --- tracebacks: metadata and policy files
    _bad_run("metadata-deep-5000", _deep_json("metadata.json", 5000), "metadata.json"),
    _bad_run("metadata-deep-100000", _deep_json("metadata.json", 100_000), "metadata.json"),
    _bad_run("policy-deep-100000", _deep_json("policy.json", 100_000), "policy.json"),
    _bad_run("policy-class-list", _edit_run(policy=_set("policy_class", ["x"])), "policy_class"),
    _bad_run("env-kwargs-string", _edit_run(meta=_set("env_kwargs", "garbage")), "env_kwargs"),
    _bad_run("observation-string", _edit_run(meta=_set("observation", "x")), "observation"),
    _bad_run("algorithm-list", _edit_run(meta=_set("algorithm", ["ppo"])), "algorithm"),
    _bad_run("residual-list", _edit_run(meta=_set("residual", ["lqr"])), "residual"),
    _bad_run("policy-weights-null", _edit_run(policy=_set("weights", None)), "key 'weights'"),
    # --- tracebacks: tune journal
    Probe("tune-journal-garbage", TUNE, 2, _bad_journal, says="t.journal"),
    Probe("tune-journal-garbage-resume", (*TUNE, "--resume"), 2, _bad_journal, says="t.journal"),
    Probe(
        "tune-storage-empty",
        ("tune", "--algo", "ppo", "--storage", "", "--trials", "1"),
        2,
        says="--storage",
    ),
    # --- tracebacks: certify
    # (swingup near upright is its catch controller: that is what gets certified)
    Probe("certify-swingup", ("certify", "--policy", "swingup"), 0, says="STABLE"),
    Probe(
        "certify-residual-swingup",
        ("certify", "--policy", "{pre}/ppo-residual-swingup-seed0"),
        1,
        says="swing",
    ),
    # --- tracebacks: train options
    Probe("train-n-envs-huge", (*TRAIN_OUT, "--n-envs", "100000"), 2, says="--n-envs"),
    Probe(
        "train-override-net-arch",
        (*TRAIN_OUT, "--override", "policy_kwargs=dict(net_arch=[-1])"),
        2,
        says="net_arch",
    ),
    Probe("train-override-no-equals", (*TRAIN_OUT, "--override", "n_steps"), 2, says="--override"),
    Probe(
        "train-history-huge", (*TRAIN_OUT, "--env-kwargs", "history=1000000000"), 2, says="history"
    ),
    Probe(
        "train-telegraph-bad-option",
        (
            *TRAIN_OUT,
            "--env",
            "FurutaNav-v0",
            "--env-kwargs",
            "commands=telegraph",
            "command_options={'horizon': -1.0}",
        ),
        2,
        says="horizon",
    ),
    Probe(
        "train-noise-nan",
        (*TRAIN_OUT, "--env-kwargs", "angle_noise_std=nan"),
        2,
        says="angle_noise_std",
    ),
    # --- also: export-policy, a dead trainer's lock
    Probe("export-policy-no-tty", ("export-policy", "{d}/run"), 2, _copy_run(), says="--yes"),
    Probe(
        "evaluate-dead-lock",
        (*EVAL, "--policy", "{d}/run", "--scenario", "hold"),
        2,
        _dead_lock,
        says="not running",
    ),
]


def _telegraph_bounded() -> bool:
    """Whether the env options bound a telegraph horizon (issue 28, item 4). Until they
    do, a horizon of 1e15 draws its schedule for minutes and its probe could only time out;
    train reports the bound's ValueError as one line (train-telegraph-bad-option)."""
    import furuta_gym
    from furuta_gym.config import FurutaConfig

    task = furuta_gym.ENV_IDS["FurutaNav-v0"][0]
    try:
        FurutaConfig.from_options(
            task=task, commands="telegraph", command_options={"horizon": 1e15}
        )
    except ValueError:
        return True
    return False


if _telegraph_bounded():
    PROBES.append(
        Probe(
            "train-telegraph-horizon",
            (
                *TRAIN_OUT,
                "--env",
                "FurutaNav-v0",
                "--env-kwargs",
                "commands=telegraph",
                "command_options={'horizon': 1e15}",
            ),
            2,
            says="horizon",
        )
    )


# ------------------------------------------------------------------------------ harness
def _limits() -> None:  # pragma: no cover  (runs in the child)
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_CAP, MEMORY_CAP))


def _tree(root: Path, skip: Path) -> dict[str, tuple[int, int]]:
    """path -> (mtime_ns, size) of everything below ``root`` except ``skip``."""
    out = {}
    for path in sorted(root.rglob("*")):
        if path == skip or skip in path.parents:
            continue
        st = path.lstat()
        out[str(path)] = (st.st_mtime_ns, st.st_size)
    return out


@dataclass
class Outcome:
    returncode: int
    stdout: str
    stderr: str
    seconds: float
    changed: list[str]


def _changed(before: list[dict], after: list[dict]) -> list[str]:
    return sorted(
        k
        for b, a in zip(before, after, strict=True)
        for k in set(b) | set(a)
        if b.get(k) != a.get(k)
    )


def run_probes(root: Path, probes: list[Probe]) -> dict[str, Outcome]:
    """Run ``probes`` (see probe_server.py) in folders below ``root``; what each did."""
    jobs, before = [], {}
    for probe in probes:
        d = root / probe.id
        (d / "cwd").mkdir(parents=True)
        if probe.setup is not None:
            probe.setup(d)
        argv = [a.replace("{d}", str(d)).replace("{pre}", str(PRE)) for a in probe.args]
        job = {"argv": argv, "cwd": str(d / "cwd"), "stdout": str(root / f"{probe.id}.out")}
        jobs.append({**job, "stderr": str(root / f"{probe.id}.err")})
        before[probe.id] = [_tree(d, d / "out")]
    pre_before = _tree(PRE, PRE / "-")
    env = {**os.environ, "PYTHONPATH": str(REPO), "MPLBACKEND": "Agg", "HOME": str(root)}
    request = {"jobs": jobs, "workers": WORKERS, "timeout": TIME_CAP}
    proc = subprocess.run(
        [sys.executable, str(Path(__file__).with_name("probe_server.py"))],
        input=json.dumps(request),
        capture_output=True,
        text=True,
        env=env,
        preexec_fn=_limits,
        timeout=TIME_CAP * len(jobs),
    )
    assert proc.returncode == 0, proc.stderr
    results = json.loads(proc.stdout)["results"]
    out = {}
    for probe, (code, seconds) in zip(probes, results, strict=True):
        d = root / probe.id
        stdout = (root / f"{probe.id}.out").read_text(errors="replace")
        stderr = (root / f"{probe.id}.err").read_text(errors="replace")
        changed = _changed(before[probe.id], [_tree(d, d / "out")])
        out[probe.id] = Outcome(int(code), stdout, stderr, seconds, changed)
    pre_changed = _changed([pre_before], [_tree(PRE, PRE / "-")])
    assert not pre_changed, f"the shipped runs changed: {pre_changed}"
    return out


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Outcome]:
    return run_probes(tmp_path_factory.mktemp("probes"), PROBES)


def test_probe_ids_are_unique() -> None:
    ids = [p.id for p in PROBES]
    assert len(ids) == len(set(ids))


@pytest.mark.parametrize("probe", PROBES, ids=lambda p: p.id)
def test_probe(probe: Probe, outcomes: dict[str, Outcome]) -> None:
    got = outcomes[probe.id]
    report = f"exit {got.returncode} in {got.seconds:.1f} s; stderr:\n{got.stderr[-2000:]}"
    assert "Traceback" not in got.stderr, report
    assert got.returncode == probe.exit_code, report
    if probe.exit_code == 0:  # the right result: ``says`` is in its output
        assert probe.says in got.stdout, f"{report}\nstdout:\n{got.stdout[-2000:]}"
    else:  # one line, the last on stderr, that names the file or option
        lines = [line for line in got.stderr.splitlines() if line.strip()]
        assert lines, report
        assert len(lines[-1]) < 400, report
        assert probe.says in lines[-1], report
    assert not got.changed, f"touched outside the output directory: {got.changed}"
