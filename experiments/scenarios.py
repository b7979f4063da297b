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
families, 400 000 Monte Carlo) keep the evaluation episodes away from the
seeds agents train on (``seed + i`` for env i, small seeds) and from those of
the agents' periodic evaluation during training (10 000 + i), which selects
their ``best/`` model; the evaluation here uses each run's final model.zip.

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
noise draws at every level); its nominal level is the ``operator`` scenario
itself. Level scenarios are named ``"<family>@<level>"`` (no spaces, ASCII units), e.g.
``"m_w@+25%"``, ``"delay@20ms"``, ``"c2@0.5mNm"``.

===============  ====================================================  =====================
family           what changes                                          levels
===============  ====================================================  =====================
m_r, m_w         rod mass, weight mass (Table 2)                       -25 %, 0, +25 %
L_r, y_m, R_h    rod length, pivot-weight distance, disk-pivot arm     -25 %, 0, +25 %
J1, c1           disk inertia, disk viscous friction                   -25 %, 0, +25 %
m_a              point mass added at y_a = 0.30 m (the MDC attachment) 0, 5, 10, 20 g
c2               Coulomb friction on the pendulum joint                0, 0.2, 0.5, 1 mN·m
w0               magnet strength (MDCParams.w0 = 5 mrad)               -50 %, 0, +50 %
angle_noise      Gaussian noise on both encoder readings               0, 0.5, 1, 2 mrad
delay            measurement delay (whole 10 ms control steps)         0, 10, 20 ms
torque_noise     Gaussian noise on the motor torque, held per step     0, 5, 10, 20 mN·m
===============  ====================================================  =====================

Monte Carlo
-----------
``montecarlo`` draws everything at once, per episode. Plant and magnet
parameters are drawn by the env at reset (``param_ranges``: every ±25 %
parameter above uniformly in its range, m_a ~ U(0, 20 g) at 0.30 m,
c2 ~ U(0, 1 mN·m), w0 ~ U(2.5, 7.5 mrad)), from the episode seed. Sensor and
actuator settings are options of a whole env, so they are drawn per episode
from the levels of their families (angle noise, delay, torque noise, each
uniformly among its levels) with ``numpy.random.default_rng([seed, i])`` for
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
``swingup_torque`` (a family)
    The torque limit: 0.05, 0.1, 0.15, 0.2 (nominal) and 0.3 N·m.

The group ``swingup-all`` names all of them. ``all`` stays the holding and
navigation comparison (policies trained on FurutaNav-v0 read 5 observation
columns, FurutaSwingUp-v0 has 7).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from furuta_gym.params import FurutaParams

__all__ = [
    "FAMILIES",
    "MAIN",
    "MONTECARLO",
    "QUICK_SCENARIOS",
    "SCENARIOS",
    "SWINGUP",
    "SWINGUP_FAMILIES",
    "SWINGUP_MONTECARLO",
    "SWINGUP_SCENARIOS",
    "Family",
    "Scenario",
    "get_scenario",
    "jsonable",
    "resolve_scenarios",
]

#: Height of the MDC's ferromagnetic attachment above the pivot, m (MDCParams.arm).
ATTACHMENT_HEIGHT = 0.30


@dataclass(frozen=True)
class Scenario:
    """A named, seeded evaluation condition.

    Parameters
    ----------
    name : str
        Unique name (``"operator"``, ``"m_w@+25%"``...).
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
            raise ValueError(f"scenario {self.name!r}: unknown env id {self.env_id!r}")
        if self.episodes < 1:
            raise ValueError(f"scenario {self.name!r}: episodes must be >= 1")

    @property
    def max_episode_steps(self) -> int:
        """The registered episode length of ``env_id``, steps."""
        import furuta_gym

        return furuta_gym.ENV_IDS[self.env_id][1]

    @property
    def task(self) -> str:
        """``"hold"`` or ``"nav"``."""
        import furuta_gym

        return furuta_gym.ENV_IDS[self.env_id][0]

    def episode_seeds(self, episodes: int | None = None) -> np.ndarray:
        """Seeds ``seed + i`` of episodes ``i = 0..episodes-1`` (default ``self.episodes``)."""
        n = self.episodes if episodes is None else _check_episodes(episodes)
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
        return [float(s.level) for s in self.levels]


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
        raise ValueError(f"episodes must be a positive integer, got {episodes!r}")
    return int(episodes)


# ----------------------------------------------------------------------- definitions
HOLD = Scenario(
    name="hold",
    description="FurutaHold-v0: no commands, initial tilt U(±0.05 rad), 10 s",
    env_id="FurutaHold-v0",
    options={},
    episodes=50,
    seed=100_000,
)
PULSES = Scenario(
    name="pulses",
    description="FurutaNav-v0: fig. 11 pulse train (R, R, L, L, 2 s), tilt U(±0.005 rad), 20 s",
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
_RELATIVE = (-25.0, 0.0, 25.0)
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
                episodes=OPERATOR.episodes,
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
        _RELATIVE,
        _percent,
        lambda v: {"params": _NOMINAL.replace(**{name: nominal * (1 + v / 100)})} if v else {},
    )


_FAMILY_LIST = [
    *(_param_family(name) for name in ("m_r", "m_w", "L_r", "y_m", "R_h", "J1", "c1")),
    _family(
        "m_a",
        f"point mass added on the pendulum at {ATTACHMENT_HEIGHT} m",
        "g",
        (0.0, 5.0, 10.0, 20.0),
        lambda v: f"{v:g} g",
        lambda v: {"params": _NOMINAL.replace(m_a=v / 1000, y_a=ATTACHMENT_HEIGHT)} if v else {},
    ),
    _family(
        "c2",
        "Coulomb friction on the pendulum joint",
        "mN·m",
        (0.0, 0.2, 0.5, 1.0),
        lambda v: f"{v:g} mN·m",
        lambda v: {"params": _NOMINAL.replace(c2=v / 1000)} if v else {},
    ),
    _family(
        "w0",
        "magnet strength w0 (5 mrad nominal)",
        "%",
        (-50.0, 0.0, 50.0),
        _percent,
        lambda v: {"mdc": {"w0": 5e-3 * (1 + v / 100)}} if v else {},
    ),
    _family(
        "angle_noise",
        "Gaussian noise on both encoder readings",
        "mrad",
        (0.0, 0.5, 1.0, 2.0),
        lambda v: f"{v:g} mrad",
        lambda v: {"angle_noise_std": v / 1000} if v else {},
    ),
    _family(
        "delay",
        "measurement delay",
        "ms",
        (0.0, 10.0, 20.0),
        lambda v: f"{v:g} ms",
        lambda v: {"measurement_delay": round(v / 10)} if v else {},
    ),
    _family(
        "torque_noise",
        "Gaussian noise on the motor torque",
        "mN·m",
        (0.0, 5.0, 10.0, 20.0),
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

#: the subset ``furuta compare --quick`` runs: the main scenarios, the extreme levels of a
#: few families (their nominal levels are the operator scenario, evaluated once), and the
#: Monte Carlo draw
QUICK_SCENARIOS: tuple[str, ...] = (
    "hold",
    "pulses",
    "operator",
    "m_w@-25%",
    "m_w@0%",
    "m_w@+25%",
    "w0@-50%",
    "w0@0%",
    "w0@+50%",
    "delay@0ms",
    "delay@20ms",
    "angle_noise@0mrad",
    "angle_noise@2mrad",
    "montecarlo",
)


def get_scenario(name: str) -> Scenario:
    """The scenario called ``name``; ValueError listing the valid names otherwise."""
    try:
        return SCENARIOS[name] if name in SCENARIOS else SWINGUP_SCENARIOS[name]
    except KeyError:
        raise ValueError(
            f"unknown scenario {name!r}; valid: {', '.join(s.name for s in MAIN)}, montecarlo, "
            f"a family ({', '.join(FAMILIES)}) for all its levels, a level such as "
            f"'m_w@+25%' (see `furuta evaluate --list`), 'main', 'quick', 'all', 'swingup' "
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
                family="swingup_torque",
                level=v,
                label=f"{v:g} N·m",
            )
            for v in (0.05, 0.1, 0.15, 0.2, 0.3)
        ),
    )
}
#: the swing-up scenarios by name, kept apart from SCENARIOS (the holding comparison);
#: get_scenario and resolve_scenarios know them, ``"swingup-all"`` names them all
SWINGUP_SCENARIOS: dict[str, Scenario] = {SWINGUP.name: SWINGUP}
for _f in SWINGUP_FAMILIES.values():
    for _s in _f.levels:
        SWINGUP_SCENARIOS[_s.name] = _s
SWINGUP_SCENARIOS[SWINGUP_MONTECARLO.name] = SWINGUP_MONTECARLO
