"""The evaluation scenarios: named, seeded, and defined here only.

A :class:`Scenario` is an environment id, its options (fields of
:class:`furuta_gym.config.FurutaConfig`), a default number of episodes and a
seed base. Episode ``i`` of a scenario is always the env reset with seed
``seed + i``, whatever the policy: every policy, classical or learned, sees
the same observations (encoders, velocity estimates, command), control rate,
torque limit, noise, delays, initial tilts, command schedules and plant draws
in a scenario. Noise is drawn from the env's own generator independently of
the actions, so the noise sequences are the same for every policy too
(common random numbers).

The seed bases (100 000 for hold, 200 000 pulses, 300 000 operator and its
families, 400 000 Monte Carlo) keep the evaluation episodes away from those
of the agents' periodic evaluation during training (10 000 + i), which
selects their ``best/`` model; the evaluation here uses each run's final
model.zip. Every scenario's seeds must lie in
:data:`furuta_gym.seeds.EVALUATION_SEEDS` (checked), and agents train only
on :data:`furuta_gym.seeds.TRAINING_SEEDS`, resumed or not, so no training
episode is ever an evaluation episode.

Main scenarios
--------------
``hold``
    FurutaHold-v0: no commands, initial tilt θ2(0) ~ U(-0.05, 0.05) rad, 10 s.
``pulses``
    FurutaNav-v0 with the fig. 11 pulse train (right, right, left, left, 2 s
    each with ±0.2 s seeded jitter), initial tilt U(-0.005, 0.005) rad, 20 s.
``operator``
    FurutaNav-v0 with the target-seeking operator (3° deadband, 0.2 s reaction
    delay, targets jumping by 20-45° every 5-8 s), 20 s.

Robustness families
-------------------
A :class:`Family` changes one thing at a time from the ``operator`` scenario
(same seeds, so the levels are paired: the same operator targets, tilts and
noise draws at every level), over a range wide enough that policies break
(breaking-point sweeps, as in RealAIGym's stress tests): 21 levels, 20
episodes each (:data:`LEVEL_EPISODES`), stepped in lockstep. Its nominal
level plays the ``operator`` scenario's episodes. Level scenarios are named
``"<family>@<level>"`` (no spaces, ASCII units), e.g. ``"m_w@+20%"``,
``"delay@20ms"``, ``"c2@0.5mNm"``.

===============  ====================================================  =====================
family           what changes                                          levels
===============  ====================================================  =====================
m_r, m_w         rod mass, weight mass (Table 2)                       -50 % .. +150 %, 10 %
L_r              rod length (kept longer than y_m)                     -15 % .. +85 %, 5 %
y_m              pivot-weight distance (the weight stays on the rod)   -60 % .. +20 %, 4 %
R_h              disk-pivot arm                                        -50 % .. +50 %, 5 %
J1               disk inertia                                          -50 % .. +150 %, 10 %
c1               disk viscous friction                                 -100 % .. +300 %, 20 %
m_a              point mass added at y_a = 0.30 m (the MDC attachment) 0 .. 100 g, 5 g
c2               Coulomb friction on the pendulum joint                0 .. 5 mN·m, 0.25
w0               magnet strength (MDCParams.w0 = 5 mrad)               ×0 .. ×3, 0.15, and ×1
angle_noise      Gaussian noise on both encoder readings               0 .. 10 mrad, 0.5
delay            measurement delay (whole 10 ms control steps: 5)      0 .. 40 ms, 10 ms
torque_noise     Gaussian noise on the motor torque, held per step     0 .. 100 mN·m, 5
===============  ====================================================  =====================

Monte Carlo
-----------
``montecarlo`` draws everything at once, per episode. Plant and magnet
parameters are drawn by the env at reset (``param_ranges``: every
parameter of the first seven families uniformly within ±25 %, m_a ~ U(0, 20 g) at 0.30 m,
c2 ~ U(0, 1 mN·m), w0 ~ U(2.5, 7.5 mrad)), from the episode seed. Sensor and
actuator settings are options of a whole env, so they are drawn per episode
(angle noise, delay, torque noise, each
uniformly among 0, 0.5, 1, 2 mrad; 0, 10, 20 ms; 0, 5, 10, 20 mN·m) with
``numpy.random.default_rng([seed, i])`` for
episode ``i``, and the episodes that drew the same settings are simulated
together in one vector env (:meth:`Scenario.episode_groups`).

Swing-up (FurutaSwingUp-v0)
---------------------------
``swingup``
    The pendulum hanging at rest, θ2(0) = π + U(-0.05, 0.05) rad, no commands,
    10 s; 100 episodes, seeds 500 000 + i.
``swingup-montecarlo``
    The same with every plant parameter and the sensors drawn as in
    ``montecarlo`` (no commands, so the magnets stay off); 100 episodes,
    seeds 600 000 + i.
``swingup_torque``, ``swingup_delay``, ``swingup_R_h`` (families)
    The torque limit: 0.05, 0.1, 0.15, 0.2 (nominal) and 0.3 N·m; the
    measurement delay: 0, 10, 20 ms; the arm R_h: -25 %, 0, +25 %. Their levels
    run one at a time (``family`` None: the torque levels cannot share a
    lockstep batch).

The group ``swingup-all`` names all of them. ``all`` stays the holding and
navigation comparison (policies trained on FurutaNav-v0 read 5 observation
columns, FurutaSwingUp-v0 has 7).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from furuta_gym.commands import PulsesConfig
from furuta_gym.params import FurutaParams
from furuta_gym.safeio import short
from furuta_gym.seeds import check_evaluation_seeds
from furuta_gym.tasks import Task

__all__ = [
    "FAMILIES",
    "MAIN",
    "MAX_EPISODES",
    "MONTECARLO",
    "QUICK_SCENARIOS",
    "SCENARIOS",
    "SWINGUP",
    "SWINGUP_FAMILIES",
    "SWINGUP_MONTECARLO",
    "SWINGUP_SCENARIOS",
    "Family",
    "Scenario",
    "ScenarioFileError",
    "check_episode_count",
    "get_scenario",
    "jsonable",
    "load_scenario_file",
    "resolve_scenarios",
]

#: Most episodes a scenario may play (``--episodes``, a scenario file's ``episodes``): the
#: per-episode metrics and episodes.csv are held in memory (about 1 kB an episode).
MAX_EPISODES = 100_000

#: Height of the MDC's ferromagnetic attachment above the pivot, m (MDCParams.arm).
ATTACHMENT_HEIGHT = 0.30


@dataclass(frozen=True)
class Scenario:
    """A named, seeded evaluation condition.

    Parameters
    ----------
    name : str
        Unique name (``"operator"``, ``"m_w@+20%"``...).
    description : str
        One line for the report.
    env_id : str
        ``"FurutaHold-v0"`` or ``"FurutaNav-v0"``.
    options : mapping
        Env options (fields of FurutaConfig), the same for every policy.
    episodes : int
        Default number of episodes.
    seed : int
        Seed base: episode ``i`` is reset with seed ``seed + i``.
    family : str, optional
        The robustness family this is a level of.
    level : float, optional
        The level's value, in the family's unit (``Family.unit``).
    label : str, optional
        The level's label (``"+25%"``, ``"10 ms"``...).
    sensor_levels : mapping of option -> tuple of values, optional
        Per-episode draws of env-wide options (Monte Carlo): episode ``i``
        takes each option uniformly among its values, with
        ``default_rng([seed, i])``.
    """

    name: str
    description: str
    env_id: str
    options: Mapping[str, Any]
    episodes: int
    seed: int
    family: str | None = None
    level: float | None = None
    label: str | None = None
    sensor_levels: Mapping[str, tuple[Any, ...]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        import furuta_gym

        if self.env_id not in furuta_gym.ENV_IDS:
            raise ValueError(f"scenario {short(self.name)}: unknown env id {short(self.env_id)}")
        if self.episodes < 1:
            raise ValueError(f"scenario {short(self.name)}: episodes must be >= 1")
        if self.episodes > MAX_EPISODES:
            raise ValueError(
                f"scenario {short(self.name)}: episodes must be at most {MAX_EPISODES}, "
                f"got {self.episodes}"
            )
        check_evaluation_seeds(self.seed, self.episodes, f"scenario {short(self.name)}:")

    @property
    def max_episode_steps(self) -> int:
        """The registered episode length of ``env_id``, steps."""
        import furuta_gym

        return furuta_gym.ENV_IDS[self.env_id][1]

    @property
    def task(self) -> Task:
        """The env's task: ``"hold"``, ``"nav"`` or ``"swingup"``."""
        import furuta_gym

        return furuta_gym.ENV_IDS[self.env_id][0]

    def episode_seeds(self, episodes: int | None = None) -> np.ndarray:
        """Seeds ``seed + i`` of episodes ``i = 0..episodes-1`` (default ``self.episodes``)."""
        n = self.episodes if episodes is None else _check_episodes(episodes)
        check_evaluation_seeds(self.seed, n, f"scenario {short(self.name)}:")
        return self.seed + np.arange(n)

    def episode_groups(
        self, episodes: int | None = None
    ) -> list[tuple[dict[str, Any], np.ndarray]]:
        """Episodes grouped by identical env options: ``[(options, episode indices), ...]``.

        One group with every episode, except with ``sensor_levels``, where
        episode ``i`` draws each listed option from ``default_rng([seed, i])``
        (so episode i's draw does not depend on how many episodes are run).
        """
        n = self.episodes if episodes is None else _check_episodes(episodes)
        if not self.sensor_levels:
            return [(dict(self.options), np.arange(n))]
        groups: dict[tuple[Any, ...], list[int]] = {}
        for i in range(n):
            rng = np.random.default_rng([self.seed, i])
            key = tuple(
                values[int(rng.integers(len(values)))] for values in self.sensor_levels.values()
            )
            groups.setdefault(key, []).append(i)
        out = []
        for key in sorted(groups, key=lambda k: groups[k][0]):
            options = dict(self.options)
            options.update(zip(self.sensor_levels, key, strict=True))
            out.append((options, np.array(groups[key])))
        return out

    def describe(self) -> dict[str, Any]:
        """A JSON-able description (for results.json)."""
        return {
            "name": self.name,
            "description": self.description,
            "env_id": self.env_id,
            "options": jsonable(dict(self.options)),
            "episodes": self.episodes,
            "seed": self.seed,
            "family": self.family,
            "level": self.level,
            "label": self.label,
            "sensor_levels": jsonable({k: list(v) for k, v in self.sensor_levels.items()}),
        }

    def key(self) -> str:
        """What determines the episodes (env, options, seeds), not the name: equal keys give
        equal episodes, so an evaluation can be shared (a family's nominal level is
        ``operator``)."""
        import json

        d = self.describe()
        return json.dumps(
            [d["env_id"], d["options"], d["seed"], d["sensor_levels"]], sort_keys=True
        )


@dataclass(frozen=True)
class Family:
    """A robustness family: one parameter changed at a time, in levels.

    Attributes
    ----------
    name : str
    description : str
    unit : str
        Unit of the level values (``"%"`` for relative changes).
    levels : tuple of Scenario
        In increasing level order; one of them is the nominal (``operator``) point.
    """

    name: str
    description: str
    unit: str
    levels: tuple[Scenario, ...]

    @property
    def values(self) -> list[float]:
        out = []
        for s in self.levels:
            assert s.level is not None  # (every level of a family has its value)
            out.append(float(s.level))
        return out


def jsonable(value: Any) -> Any:
    """Options as JSON-able values: dataclasses (FurutaParams, MDCParams) become dicts."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {"type": type(value).__name__, **jsonable(dataclasses.asdict(value))}
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _check_episodes(episodes: Any) -> int:
    if isinstance(episodes, bool) or not isinstance(episodes, (int, np.integer)) or episodes < 1:
        raise ValueError(f"episodes must be a positive integer, got {short(episodes)}")
    if episodes > MAX_EPISODES:
        raise ValueError(f"episodes must be at most {MAX_EPISODES}, got {episodes}")
    return int(episodes)


def check_episode_count(scenarios: Sequence[Scenario], episodes: int | None) -> None:
    """Raise ValueError unless ``episodes`` (``--episodes``; None: each scenario's own) is at
    most :data:`MAX_EPISODES` and keeps every scenario's seeds in the evaluation range
    (the checks a scenario file's ``episodes`` gets), before anything is allocated."""
    if episodes is None:
        return
    try:
        n = _check_episodes(episodes)
    except ValueError as exc:
        raise ValueError(f"--episodes: {exc}") from None
    for s in scenarios:
        check_evaluation_seeds(s.seed, n, f"--episodes {n}: scenario {s.name!r}:")


# ----------------------------------------------------------------------- definitions
HOLD = Scenario(
    name="hold",
    description="FurutaHold-v0: no commands, initial tilt U(±0.05 rad), 10 s",
    env_id="FurutaHold-v0",
    options={},
    episodes=50,
    seed=100_000,
)


def pulse_train_text(config: PulsesConfig, duration: float) -> str:
    """The presses a pulse train makes in ``duration`` s, e.g. ``R R L L R R``, nominal times.

    Press k starts at ``start + k·(press + pause)`` (before the seeded jitter) with
    the direction ``pattern[k mod len]``: R for SW2 (+1), L for SW1 (-1).
    """
    period = config.press + config.pause
    n = max(0, math.ceil((duration - config.start) / period))
    letters = [
        "R" if config.pattern[k % len(config.pattern)] > 0 else "L"
        for k in range(n)
        if config.start + k * period < duration
    ]
    return " ".join(letters)


PULSES = Scenario(
    name="pulses",
    description=(
        f"FurutaNav-v0: fig. 11 pulse train {pulse_train_text(PulsesConfig(), 20.0)} "
        f"({PulsesConfig().press:g} s presses, {PulsesConfig().pause:g} s apart), "
        "tilt U(±0.005 rad), 20 s"
    ),
    env_id="FurutaNav-v0",
    options={"commands": "pulses", "init_tilt": 0.005},
    episodes=20,
    seed=200_000,
)
OPERATOR = Scenario(
    name="operator",
    description="FurutaNav-v0: the target-seeking operator steers the disk, 20 s",
    env_id="FurutaNav-v0",
    options={"commands": "operator"},
    episodes=50,
    seed=300_000,
)
MAIN: tuple[Scenario, ...] = (HOLD, PULSES, OPERATOR)

_NOMINAL = FurutaParams.table2()
#: episodes per robustness level (the levels of a family run in lockstep; the protocol's
#: budget in docs/site/protocol.md: 8 policies over every scenario in about 15 min of CPU on
#: 2 cores)
LEVEL_EPISODES = 20
#: levels per family (the delay family has 5: whole 10 ms control steps)
LEVELS = 21


def _levels(low: float, step: float, count: int = LEVELS) -> tuple[float, ...]:
    """``count`` evenly spaced levels from ``low`` (rounded, so the nominal 0 is exact)."""
    return tuple(round(low + i * step, 9) + 0.0 for i in range(count))


#: relative levels (%) of each parameter family: as far as the physics allows (every
#: parameter stays positive, the centre of mass above the pivot)
_RELATIVE = {
    "m_r": _levels(-50.0, 10.0),  # ×0.5 - ×2.5
    "m_w": _levels(-50.0, 10.0),
    "L_r": _levels(-15.0, 5.0),  # ×0.85 - ×1.85: the rod stays longer than y_m = 0.39 m
    "y_m": _levels(-60.0, 4.0),  # ×0.4 - ×1.2: the weight stays on the rod (L_r = 0.47 m)
    "R_h": _levels(-50.0, 5.0),
    "J1": _levels(-50.0, 10.0),  # ×0.5 - ×2.5
    "c1": _levels(-100.0, 20.0),  # ×0 - ×4
}
_PARAM_TEXT = {
    "m_r": "pendulum rod mass m_r",
    "m_w": "pendulum weight mass m_w",
    "L_r": "rod length L_r",
    "y_m": "pivot-to-weight distance y_m",
    "R_h": "disk-axis-to-pivot distance R_h",
    "J1": "disk inertia J1",
    "c1": "disk viscous friction c1",
}


def _family(
    name: str,
    description: str,
    unit: str,
    values: Iterable[float],
    label: Callable[[float], str],
    overrides: Callable[[float], dict[str, Any]],
) -> Family:
    levels = []
    for value in values:
        extra = overrides(value)
        if not extra:  # the nominal point is the operator scenario itself
            options = dict(OPERATOR.options)
        else:
            options = {**OPERATOR.options, **extra}
        text = label(value)
        levels.append(
            Scenario(
                name=f"{name}@{_compact(text)}",
                description=f"operator scenario, {description} {text}",
                env_id=OPERATOR.env_id,
                options=options,
                episodes=LEVEL_EPISODES,
                seed=OPERATOR.seed,
                family=name,
                level=float(value),
                label=text,
            )
        )
    return Family(name, description, unit, tuple(levels))


def _compact(label: str) -> str:
    """A level label as it appears in a scenario name: no spaces, ASCII units."""
    return label.replace(" ", "").replace("·", "")


def _percent(value: float) -> str:
    return f"{value:+.0f}%" if value else "0%"


def _param_family(name: str) -> Family:
    nominal = getattr(_NOMINAL, name)
    return _family(
        name,
        _PARAM_TEXT[name],
        "%",
        _RELATIVE[name],
        _percent,
        lambda v: {"params": _NOMINAL.replace(**{name: nominal * (1 + v / 100)})} if v else {},
    )


_FAMILY_LIST = [
    *(_param_family(name) for name in ("m_r", "m_w", "L_r", "y_m", "R_h", "J1", "c1")),
    _family(
        "m_a",
        f"point mass added on the pendulum at {ATTACHMENT_HEIGHT} m",
        "g",
        _levels(0.0, 5.0),  # 0 - 100 g
        lambda v: f"{v:g} g",
        lambda v: {"params": _NOMINAL.replace(m_a=v / 1000, y_a=ATTACHMENT_HEIGHT)} if v else {},
    ),
    _family(
        "c2",
        "Coulomb friction on the pendulum joint",
        "mN·m",
        _levels(0.0, 0.25),  # 0 - 5 mN·m
        lambda v: f"{v:g} mN·m",
        lambda v: {"params": _NOMINAL.replace(c2=v / 1000)} if v else {},
    ),
    _family(
        "w0",
        "magnet strength w0 (5 mrad nominal)",
        "%",
        tuple(sorted({*_levels(-100.0, 15.0), 0.0})),  # ×0 - ×3 and the nominal ×1 (22)
        _percent,
        lambda v: {"mdc": {"w0": 5e-3 * (1 + v / 100)}} if v else {},
    ),
    _family(
        "angle_noise",
        "Gaussian noise on both encoder readings",
        "mrad",
        _levels(0.0, 0.5),  # 0 - 10 mrad
        lambda v: f"{v:g} mrad",
        lambda v: {"angle_noise_std": v / 1000} if v else {},
    ),
    _family(
        "delay",
        "measurement delay",
        "ms",
        _levels(0.0, 10.0, 5),  # 0 - 40 ms: the env delays by whole 10 ms control steps
        lambda v: f"{v:g} ms",
        lambda v: {"measurement_delay": round(v / 10)} if v else {},
    ),
    _family(
        "torque_noise",
        "Gaussian noise on the motor torque",
        "mN·m",
        _levels(0.0, 5.0),  # 0 - 100 mN·m (the torque limit is 200 mN·m)
        lambda v: f"{v:g} mN·m",
        lambda v: {"torque_noise_std": v / 1000} if v else {},
    ),
]
#: family name -> Family
FAMILIES: dict[str, Family] = {f.name: f for f in _FAMILY_LIST}


def _montecarlo() -> Scenario:
    ranges: dict[str, tuple[float, float]] = {}
    for name in _PARAM_TEXT:
        nominal = getattr(_NOMINAL, name)
        ranges[name] = (0.75 * nominal, 1.25 * nominal)
    ranges["m_a"] = (0.0, 0.020)
    ranges["c2"] = (0.0, 1e-3)
    ranges["w0"] = (2.5e-3, 7.5e-3)
    return Scenario(
        name="montecarlo",
        description="operator scenario with every parameter, the magnets and the sensors "
        "drawn at once per episode",
        env_id=OPERATOR.env_id,
        options={
            **OPERATOR.options,
            "params": _NOMINAL.replace(y_a=ATTACHMENT_HEIGHT),
            "param_ranges": ranges,
        },
        episodes=100,
        seed=400_000,
        sensor_levels={
            "angle_noise_std": (0.0, 5e-4, 1e-3, 2e-3),
            "measurement_delay": (0, 1, 2),
            "torque_noise_std": (0.0, 5e-3, 1e-2, 2e-2),
        },
    )


MONTECARLO = _montecarlo()

#: every scenario by name: the main ones, every family level, and the Monte Carlo draw
SCENARIOS: dict[str, Scenario] = {s.name: s for s in MAIN}
for _f in _FAMILY_LIST:
    for _s in _f.levels:
        SCENARIOS[_s.name] = _s
SCENARIOS[MONTECARLO.name] = MONTECARLO

#: the subset ``furuta compare --quick`` runs: the main scenarios, a coarse subset of the
#: levels of a few families (every fifth level: 5 of 21), and the Monte Carlo draw
QUICK_SCENARIOS: tuple[str, ...] = (
    "hold",
    "pulses",
    "operator",
    *(FAMILIES["m_w"].levels[i].name for i in (0, 5, 10, 15, 20)),
    *(s.name for s in FAMILIES["w0"].levels if s.level in (-100.0, 0.0, 80.0, 200.0)),
    *(s.name for s in FAMILIES["delay"].levels if s.level in (0.0, 20.0, 40.0)),
    *(FAMILIES["angle_noise"].levels[i].name for i in (0, 5, 10, 20)),
    "montecarlo",
)


def get_scenario(name: str) -> Scenario:
    """The scenario called ``name``; ValueError listing the valid names otherwise."""
    try:
        return SCENARIOS[name] if name in SCENARIOS else SWINGUP_SCENARIOS[name]
    except KeyError:
        raise ValueError(
            f"unknown scenario {short(name)}; valid: {', '.join(s.name for s in MAIN)}, "
            "montecarlo, "
            f"a family ({', '.join(FAMILIES)}) for all its levels, a level such as "
            f"'m_w@+20%' (see `furuta evaluate --list`), 'main', 'quick', 'all', 'swingup' "
            f"or 'swingup-all'"
        ) from None


def resolve_scenarios(names: Iterable[str]) -> list[Scenario]:
    """Expand names into scenarios, in order, without duplicates.

    A name is a scenario, a family (all its levels), ``"main"`` (hold, pulses,
    operator), ``"quick"`` (:data:`QUICK_SCENARIOS`), ``"all"`` (every holding and
    navigation scenario) or ``"swingup-all"`` (every swing-up scenario). Raises
    ValueError on an unknown name or an empty list.
    """
    out: dict[str, Scenario] = {}
    for name in names:
        if name == "all":
            chosen = list(SCENARIOS.values())
        elif name == "swingup-all":
            chosen = list(SWINGUP_SCENARIOS.values())
        elif name == "main":
            chosen = list(MAIN)
        elif name == "quick":
            chosen = [SCENARIOS[n] for n in QUICK_SCENARIOS]
        elif name in FAMILIES:
            chosen = list(FAMILIES[name].levels)
        elif name in SWINGUP_FAMILIES:
            chosen = list(SWINGUP_FAMILIES[name].levels)
        else:
            chosen = [get_scenario(name)]
        for s in chosen:
            out.setdefault(s.name, s)
    if not out:
        raise ValueError("no scenario given")
    return list(out.values())


# ----------------------------------------------------------------------- user files
#: the keys of a scenario in a scenario file
SCENARIO_FILE_KEYS = ("name", "env_id", "options", "episodes", "seed", "description")
_REQUIRED_KEYS = ("name", "env_id", "episodes", "seed")


class ScenarioFileError(ValueError):
    """A scenario file that cannot be read; the message names the file, entry and key."""


def scenario_from_mapping(entry: Mapping[str, Any], where: str = "scenario") -> Scenario:
    """A :class:`Scenario` from the keys of a scenario file (see :func:`load_scenario_file`).

    Raises
    ------
    ScenarioFileError
        Naming the bad key: unknown, missing, of the wrong type, or an env
        option the env rejects.
    """
    import furuta_gym
    from furuta_gym.config import FurutaConfig

    if not isinstance(entry, Mapping):
        raise ScenarioFileError(f"{where}: must be a mapping of {', '.join(SCENARIO_FILE_KEYS)}")
    unknown = [k for k in entry if k not in SCENARIO_FILE_KEYS]
    if unknown:
        raise ScenarioFileError(
            f"{where}: unknown key {short(unknown[0])}; valid keys: {', '.join(SCENARIO_FILE_KEYS)}"
        )
    for key in _REQUIRED_KEYS:
        if key not in entry:
            raise ScenarioFileError(f"{where}: missing key {short(key)}")
    name = entry["name"]
    if not isinstance(name, str) or not name.strip() or any(c.isspace() for c in name):
        raise ScenarioFileError(f"{where}: key 'name' must be a non-empty string without spaces")
    where = f"{where} {short(name)}"
    builtin = name in SCENARIOS or name in FAMILIES or name in SWINGUP_SCENARIOS
    if builtin or name in SWINGUP_FAMILIES or name in ("main", "quick", "all", "swingup-all"):
        raise ScenarioFileError(f"{where}: key 'name' is a built-in scenario's name; pick another")
    env_id = entry["env_id"]
    if not isinstance(env_id, str) or env_id not in furuta_gym.ENV_IDS:
        raise ScenarioFileError(
            f"{where}: key 'env_id' must be one of {', '.join(furuta_gym.ENV_IDS)}, "
            f"got {short(env_id)}"
        )
    for key in ("episodes", "seed"):
        value = entry[key]
        if isinstance(value, bool) or not isinstance(value, int) or value < (key == "episodes"):
            low = 1 if key == "episodes" else 0
            raise ScenarioFileError(
                f"{where}: key {short(key)} must be an integer >= {low}, got {short(value)}"
            )
    if entry["episodes"] > MAX_EPISODES:
        raise ScenarioFileError(
            f"{where}: key 'episodes' must be at most {MAX_EPISODES}, got {entry['episodes']}"
        )
    description = entry.get("description", f"{env_id}, from a scenario file")
    if not isinstance(description, str):
        raise ScenarioFileError(f"{where}: key 'description' must be a string")
    raw = entry.get("options") or {}
    if not isinstance(raw, Mapping):
        raise ScenarioFileError(f"{where}: key 'options' must be a mapping of env options")
    options = dict(raw)
    params = options.get("params")
    if isinstance(params, Mapping):
        try:
            options["params"] = _NOMINAL.replace(**dict(params))
        except (TypeError, ValueError) as exc:
            raise ScenarioFileError(f"{where}: key 'options.params': {exc}") from None
    try:
        FurutaConfig.from_options(task=furuta_gym.ENV_IDS[env_id][0], **options)
    except (TypeError, ValueError) as exc:
        raise ScenarioFileError(f"{where}: key 'options': {exc}") from None
    try:
        return Scenario(
            name=name,
            description=description,
            env_id=env_id,
            options=options,
            episodes=entry["episodes"],
            seed=entry["seed"],
        )
    except ValueError as exc:
        raise ScenarioFileError(f"{where}: key 'seed': {exc}") from None


def load_scenario_file(path: str | Any) -> list[Scenario]:
    """Read scenarios from a YAML file.

    The file holds one scenario (a mapping) or a list of them, each with the
    keys ``name`` (no spaces, not a built-in name), ``env_id``
    (``FurutaHold-v0`` or ``FurutaNav-v0``), ``options`` (env options, the
    fields of :class:`furuta_gym.config.FurutaConfig`; ``params`` may be a
    parameter set's name, ``table2`` or ``paper_fit``, or a mapping of
    :class:`furuta_gym.params.FurutaParams` fields applied over ``table2``),
    ``episodes``, ``seed`` (episode i is reset with seed + i, below 2³¹) and
    an optional ``description``.

    Raises
    ------
    ScenarioFileError
        When the file cannot be read or parsed, or an entry is bad (the
        message names the key), or two entries share a name.
    """
    from pathlib import Path

    from furuta_gym.safeio import InputError, load_yaml, read_text

    path = Path(path)
    try:
        doc = load_yaml(read_text(path, what="scenario file"), path)
    except FileNotFoundError:
        raise ScenarioFileError(f"{path}: cannot read: no such file") from None
    except InputError as exc:
        raise ScenarioFileError(str(exc)) from None
    entries = doc if isinstance(doc, list) else [doc]
    if not entries or doc is None:
        raise ScenarioFileError(f"{path}: no scenario in the file")
    out: list[Scenario] = []
    for i, entry in enumerate(entries):
        scenario = scenario_from_mapping(entry, f"{path}: scenario {i + 1}")
        if any(s.name == scenario.name for s in out):
            raise ScenarioFileError(
                f"{path}: scenario {i + 1}: key 'name' {short(scenario.name)} twice"
            )
        out.append(scenario)
    return out


# ------------------------------------------------------------------ swing-up (issue 16)
SWINGUP = Scenario(
    name="swingup",
    description="FurutaSwingUp-v0: from hanging at rest, θ2(0) = π + U(±0.05 rad), 10 s",
    env_id="FurutaSwingUp-v0",
    options={},
    episodes=100,
    seed=500_000,
)
SWINGUP_MONTECARLO = dataclasses.replace(
    MONTECARLO,
    name="swingup-montecarlo",
    description="swingup scenario with every parameter and the sensors drawn at once per "
    "episode (as montecarlo)",
    env_id=SWINGUP.env_id,
    options={k: v for k, v in MONTECARLO.options.items() if k != "commands"},
    seed=600_000,
)
SWINGUP_FAMILIES: dict[str, Family] = {
    "swingup_torque": Family(
        "swingup_torque",
        "motor torque limit (FurutaSwingUp-v0)",
        "N·m",
        tuple(
            dataclasses.replace(
                SWINGUP,
                name=f"swingup_torque@{v:g}Nm",
                description=f"swingup scenario, torque limit {v:g} N·m",
                options={"torque_limit": v} if v != 0.2 else {},
                family=None,  # no lockstep: the levels differ in torque limit
                level=v,
                label=f"{v:g} N·m",
            )
            for v in (0.05, 0.1, 0.15, 0.2, 0.3)
        ),
    ),
    "swingup_delay": Family(
        "swingup_delay",
        "measurement delay (FurutaSwingUp-v0)",
        "ms",
        tuple(
            dataclasses.replace(
                SWINGUP,
                name=f"swingup_delay@{v}ms",
                description=f"swingup scenario, measurement delay {v} ms",
                options={"measurement_delay": v // 10} if v else {},
                family=None,
                level=float(v),
                label=f"{v} ms",
            )
            for v in (0, 10, 20)
        ),
    ),
    "swingup_R_h": Family(
        "swingup_R_h",
        "disk-axis-to-pivot distance R_h (FurutaSwingUp-v0)",
        "%",
        tuple(
            dataclasses.replace(
                SWINGUP,
                name=f"swingup_R_h@{_percent(v)}",
                description=f"swingup scenario, disk-axis-to-pivot distance R_h {_percent(v)}",
                options={"params": _NOMINAL.replace(R_h=_NOMINAL.R_h * (1 + v / 100))} if v else {},
                family=None,
                level=v,
                label=_percent(v),
            )
            for v in (-25.0, 0.0, 25.0)
        ),
    ),
}
#: the swing-up scenarios by name, kept apart from SCENARIOS (the holding comparison);
#: get_scenario and resolve_scenarios know them, ``"swingup-all"`` names them all
SWINGUP_SCENARIOS: dict[str, Scenario] = {SWINGUP.name: SWINGUP}
for _f in SWINGUP_FAMILIES.values():
    for _s in _f.levels:
        SWINGUP_SCENARIOS[_s.name] = _s
SWINGUP_SCENARIOS[SWINGUP_MONTECARLO.name] = SWINGUP_MONTECARLO
