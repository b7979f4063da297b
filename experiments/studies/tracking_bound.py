"""A convex lower bound on the operator's RMS tracking error under the held bound (issue 24).

Is issue 24's tracking target, operator RMS tracking ≤ 0.8× ``hinf`` (13.4°), reachable at
all while the pendulum stays under the protocol's held bound (|θ2| < 1° after 1 s,
:data:`furuta_gym.metrics.HELD_DEG`, :data:`~furuta_gym.metrics.SETTLING_TIME`)? The target
trajectory does not depend on the controller (the operator's piecewise-constant target,
:func:`furuta_gym.commands.draw_schedule`), so the best tracking any input sequence can give
on a given episode is a convex program.

The episodes
    The protocol's nominal operator scenario (:data:`experiments.protocol.scenarios.OPERATOR`:
    FurutaNav-v0, 20 s, seeds 300 000 + i). Each is reset by the env itself; its initial
    state, its drawn schedule and the target in force after each step (the kernel's
    ``furuta_gym.commands.advance_schedule`` at t_k = k·Δt) are read from the batch.
    The error is the metric's own (:func:`furuta_gym.metrics.episode_metrics`'
    ``rms_tracking``, computed on the optimal trajectory): RMS over k = 1..T of θ1_k − r_k.

The model (a relaxation of everything but the linearization)
    * the linearization (10) of the env's nominal plant with θ1 added
      (:func:`baselines.loop.plant_model`), at the control period by exact zero-order hold
      (:func:`baselines.loop.zoh`); the motor torque per step within ±``torque_limit``;
    * the magnets as a **free input** w (their equivalent tilt, the B1 column of (10)), held
      per step, within ±w_max: w_max is the magnets' torque of one coil at full current at
      the largest lean allowed (:func:`furuta_gym.commands.magnet_torque`, the gap shrinks
      as the pendulum leans: 7.34 mrad at 1°, against w0 = 5 mrad upright). Whatever the
      operator presses and whatever the coils' lag is feasible, and the controller may even
      use w to brake, which the real operator never does: a relaxation, so a valid bound;
    * |θ2_k| ≤ the lean bound for the steps the held metric reads (t_k > 1 s), and
      |θ2_k| ≤ θ2_lim (no fall; w_max at θ2_lim) before.

Information structures (from most generous to least)
    ``clairvoyant`` (a)
        The whole target trajectory known in advance: one program per episode. A lower bound
        on every controller whatsoever, on each evaluation episode itself.
    ``no-preview`` (b)
        Each jump's direction known only from the step it takes effect: the torque u_k of
        step k (applied from t_{k−1}) may depend on a jump taking effect at step k_j only if
        k > k_j. Implemented by non-anticipativity on a scenario tree: the sibling episodes
        with the same jump times and sizes and every sign the operator could have drawn
        (a fair coin, forced where the target would leave ±``max_excursion``), with their
        probabilities. Inputs must agree across siblings until their sign histories differ.
        The controller is still told the jump times and sizes in advance (generous), and the
        magnets' w_k may depend on jump j only if k > k_j + D (D = the operator's reaction
        delay in steps: the operator's switch changes at the end of step k_j + D at the
        earliest; this is the real operator's causality, not a restriction on the
        controller). The result is a lower bound on the **expected** RMS tracking of any
        such controller over the siblings, of which the evaluation episode is one draw; the
        mean over the episodes is a lower bound on the expected mean over the draw.
    ``command`` (c)
        As (b), but the torque may depend on jump j only for k > k_j + D: what a controller
        that sees the switches (and the encoders, which the magnets move only after the
        switch does) can know. Still told the jump times and sizes.

    (b) and (c) are also given the clairvoyant value over the same siblings (``clairvoyant``
    over the tree) so that the three rows of a table compare the same episodes; on the
    evaluation's own episodes, ``clairvoyant`` is reported separately.

Magnets ``off`` (w ≡ 0) is offered beside the relaxation: it is **not** a bound (the real
magnets do help in the accelerating half of a move), only a measure of how much of the
bound's room is the free magnet input.

Run::

    python -m experiments.studies.tracking_bound [--episodes N] [--lean 1,1.5,2]
        [--structures clairvoyant,no-preview,command] [--magnets free|off] [--json F]

Every program is solved by Clarabel through cvxpy and accepted when Clarabel reports it
solved, or almost solved with its primal and dual objectives within :data:`GAP_TOL`
(relative), and its residuals cannot have moved the optimum by more than
:data:`RESIDUAL_EFFECT` to first order (``_check_solution``; the table's "accuracy" is
the largest such effect). Otherwise it is solved once more with Clarabel's equilibration off
(the same program; counted as ``retries``), and is then an error (exit 1), never a fallback.
Bad arguments exit 2.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = [
    "HINF_TRACKING",
    "MAGNETS",
    "STRUCTURES",
    "TARGET_RATIO",
    "BoundResult",
    "Branch",
    "OperatorEpisode",
    "Plant",
    "SolveError",
    "format_table",
    "linearization_check",
    "magnet_bound",
    "main",
    "operator_episodes",
    "sign_tree",
    "study",
    "tracking_bound",
]

#: the information structures, most generous first
STRUCTURES = ("clairvoyant", "no-preview", "command")
#: the magnet models: ``free`` (the relaxation, a bound), ``off`` (w ≡ 0, not a bound)
MAGNETS = ("free", "off")
#: ``hinf``'s (16) nominal operator RMS tracking on the board (README leaderboard, v3), degrees
HINF_TRACKING = 16.7
#: issue 24's tracking target, a fraction of ``hinf``'s
TARGET_RATIO = 0.8

_DEG = math.degrees(1.0)
#: options for Clarabel: tolerances far tighter than its 1e-8 defaults. With the defaults a
#: 300-step tree program once came back "Solved" 9 % below its optimum (14.905° against
#: 16.305°, which tighter tolerances and the retry's settings both give), with residuals too
#: small to show it: the equilibrated problem's tolerances are loose in the original units.
SOLVER_OPTIONS: dict[str, Any] = {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10}
#: the largest relative gap between Clarabel's primal and dual objectives accepted from its
#: ``AlmostSolved`` status (see ``_solve``)
GAP_TOL = 1e-6
#: options of the one retry after a status other than ``optimal`` (see ``_solve``)
RETRY_OPTIONS: dict[str, Any] = {**SOLVER_OPTIONS, "equilibrate_enable": False}
#: largest residual of the dynamics (rad, rad/s) or excess over a bound (in the bound's
#: units) accepted in a solution (see ``_check_solution``)
RESIDUAL_TOL = 1e-5
#: largest first-order effect of the residuals on the objective accepted, relative (the
#: study reports the largest effect seen)
RESIDUAL_EFFECT = 1e-2


class SolveError(RuntimeError):
    """A convex program did not solve to an ``optimal`` status (never a silent fallback)."""


@dataclass(frozen=True)
class OperatorEpisode:
    """One nominal operator episode's target, as the env draws it.

    Attributes
    ----------
    seed : int
        The reset seed.
    x0 : ndarray (4,)
        The initial true state [θ1, θ̇1, θ2, θ̇2], rad and rad/s.
    target : ndarray (T,)
        r_k, the target in force after step k = 1..T, rad.
    jumps : ndarray (J,) of int
        The steps k_j (1-based) at which the target takes a new value.
    sizes : ndarray (J,)
        |r after − r before| at each jump, rad.
    start : float
        The target before the first jump (the starting disk angle), rad.
    max_excursion : float
        The operator's bound on |target − start|, rad (a sign that would exceed it is flipped).
    """

    seed: int
    x0: np.ndarray
    target: np.ndarray
    jumps: np.ndarray
    sizes: np.ndarray
    start: float
    max_excursion: float

    @property
    def steps(self) -> int:
        """T, the number of steps."""
        return len(self.target)


@dataclass(frozen=True)
class Branch:
    """A sibling of an episode: its jump signs, their probability and its target (T,), rad."""

    probability: float
    signs: tuple[int, ...]
    target: np.ndarray


@dataclass(frozen=True)
class Plant:
    """The discrete linear plant and the protocol's bounds the programs use.

    ``x_{k+1} = Phi x_k + G[:, 0] u_k + G[:, 1] w_k`` on x = [θ1, θ̇1, θ2, θ̇2] (rad, rad/s),
    u the motor torque (N·m), w the magnets' equivalent tilt (rad), at ``dt`` s.
    """

    Phi: np.ndarray
    G: np.ndarray
    dt: float
    torque_limit: float
    theta2_limit: float
    settle: int
    reaction: int
    config: Any = field(repr=False)

    @classmethod
    def for_config(cls, config: Any) -> Plant:
        """The plant of a :class:`furuta_gym.config.FurutaConfig` (its nominal parameters)."""
        from baselines.loop import plant_model, zoh
        from furuta_gym.batch import G_OP_DELAY, FurutaBatch
        from furuta_gym.metrics import SETTLING_TIME

        A4, Bu, Bw = plant_model(config)
        Phi, G = zoh(A4, np.hstack([Bu, Bw[:, :1]]), config.dt)
        reaction = int(FurutaBatch(config, 1).cfg[G_OP_DELAY])  # the kernel's own delay
        return cls(
            Phi=Phi,
            G=G,
            dt=float(config.dt),
            torque_limit=float(config.torque_limit),
            theta2_limit=float(config.theta2_limit),
            settle=round(SETTLING_TIME / config.dt),  # as episode_metrics
            reaction=reaction,
            config=config,
        )


@dataclass
class BoundResult:
    """The bound on one episode (or its siblings).

    Attributes
    ----------
    rms_tracking : float
        The bound: the expected RMS tracking over the branches (one branch: the episode's), deg.
    branches : list of float
        Each branch's RMS tracking on the optimal inputs, deg (``episode_metrics``).
    probabilities : list of float
        Each branch's probability.
    steady_max_theta2 : float
        The largest steady |θ2| over the branches, deg (≤ the lean bound).
    solve_time : float
        Wall time of the solves, s.
    retries : int
        How many programs needed the retry of ``_solve``.
    residual_effect : float
        The largest first-order effect of a program's residuals on its objective, relative.
    states : list of ndarray
        Each branch's optimal states (T + 1, 4); ``torque``, ``w``: inputs (T,) per branch.
    """

    rms_tracking: float
    branches: list[float]
    probabilities: list[float]
    steady_max_theta2: float
    solve_time: float
    retries: int
    residual_effect: float
    states: list[np.ndarray] = field(repr=False)
    torque: list[np.ndarray] = field(repr=False)
    w: list[np.ndarray] = field(repr=False)


def magnet_bound(config: Any, lean: float) -> float:
    """The largest equivalent tilt the magnets can give at |θ2| ≤ ``lean`` (rad), rad.

    One coil at full current with the pendulum leaning ``lean`` toward it
    (:func:`furuta_gym.commands.magnet_torque`: the gap shrinks as it leans), over m g l_cg.
    Two coils pull opposite ways, so this bounds any mix of currents in [0, 1].
    """
    from furuta_gym.commands import magnet_coefficients, magnet_torque

    mag = magnet_coefficients(config.mdc, config.params, config.dt / config.substeps)
    return float(magnet_torque(mag, lean, 0.0, 1.0) / config.params.mgl)


def operator_episodes(
    episodes: int, steps: int | None = None, state: Sequence[float] | None = None
) -> tuple[list[OperatorEpisode], Plant]:
    """The first ``episodes`` episodes of the nominal operator scenario, and its plant.

    Parameters
    ----------
    episodes : int
        How many (seeds 300 000 + i, i < episodes).
    steps : int, optional
        Cut each episode to its first ``steps`` steps (default: the registered 2000).
    state : sequence of 4 floats, optional
        Start from this true state instead of the drawn tilt (the schedule is drawn as usual).
    """
    import gymnasium as gym

    import furuta_gym  # noqa: F401  (registers the envs)
    from experiments.protocol.scenarios import OPERATOR
    from furuta_gym.batch import I_NEV
    from furuta_gym.commands import advance_schedule

    horizon = OPERATOR.max_episode_steps
    T = horizon if steps is None else int(steps)
    if not 1 <= T <= horizon:
        raise ValueError(f"steps must be in 1..{horizon}, got {steps}")
    env = gym.make(OPERATOR.env_id, **OPERATOR.options)
    try:
        unwrapped = env.unwrapped
        config = unwrapped.config  # type: ignore[attr-defined]
        batch = unwrapped.batch  # type: ignore[attr-defined]
        out = []
        options = None if state is None else {"state": np.asarray(state, dtype=np.float64)}
        for seed in OPERATOR.episode_seeds(episodes).tolist():
            env.reset(seed=seed, options=options)
            n = int(batch.ist[0, I_NEV])
            sched = batch.sched[0, :n].copy()
            ptr, value = advance_schedule(sched, n, 0, 0.0, math.nan)
            start = float(value)
            target = np.empty(T)
            for k in range(1, T + 1):  # the kernel's time after step k is k·Δt
                ptr, value = advance_schedule(sched, n, ptr, k * config.dt, value)
                target[k - 1] = value
            previous = np.concatenate([[start], target[:-1]])
            jumps = np.flatnonzero(target != previous)
            out.append(
                OperatorEpisode(
                    seed=int(seed),
                    x0=batch.x[0].copy(),
                    target=target,
                    jumps=jumps + 1,
                    sizes=np.abs(target[jumps] - previous[jumps]),
                    start=start,
                    max_excursion=float(config.command_options.max_excursion),
                )
            )
    finally:
        env.close()
    return out, Plant.for_config(config)


def sign_tree(episode: OperatorEpisode) -> list[Branch]:
    """The siblings of ``episode``: its jump times and sizes with every sign the operator
    could have drawn, and their probabilities (:func:`furuta_gym.commands.draw_schedule`:
    a fair coin, flipped when the target would leave ±``max_excursion`` of the start)."""
    level: list[tuple[float, tuple[int, ...], float]] = [(1.0, (), 0.0)]
    for size in episode.sizes.tolist():
        nxt: list[tuple[float, tuple[int, ...], float]] = []
        for p, signs, rel in level:
            allowed = [s for s in (1, -1) if abs(rel + s * size) <= episode.max_excursion]
            nxt.extend((p / len(allowed), (*signs, s), rel + s * size) for s in allowed)
        level = nxt
    branches = []
    for p, signs, _ in level:
        target = np.full(episode.steps, episode.start)
        rel = 0.0
        for k, size, s in zip(episode.jumps.tolist(), episode.sizes.tolist(), signs, strict=True):
            rel += s * size
            target[k - 1 :] = episode.start + rel
        branches.append(Branch(p, signs, target))
    return branches


def _real_branch(episode: OperatorEpisode) -> Branch:
    signs = tuple(
        int(np.sign(episode.target[k - 1] - (episode.target[k - 2] if k > 1 else episode.start)))
        for k in episode.jumps.tolist()
    )
    return Branch(1.0, signs, episode.target)


def _solve(problem: Any, what: str) -> tuple[int, float]:
    """Solve ``problem`` with Clarabel to a checked optimum.

    Returns the retries used (0 or 1) and the residuals' first-order effect on the
    objective, relative (``_check_solution``).

    Accepted: Clarabel's ``Solved``; or its ``AlmostSolved`` (cvxpy's
    ``optimal_inaccurate``) when its own primal and dual objectives agree within
    :data:`GAP_TOL` (relative). Either must then pass ``_check_solution``. A first
    attempt with Clarabel's defaults (:data:`SOLVER_OPTIONS`) that is not accepted is solved
    again, once, with its equilibration off (:data:`RETRY_OPTIONS`): the same program, so
    the same optimum. Not accepted then is a :class:`SolveError`.
    """
    import cvxpy as cp

    data, chain, inverse = problem.get_problem_data(cp.CLARABEL)
    for step in inverse:  # what Problem.solve records for the inversion (no options here)
        if getattr(step, "solver_options", False) is None:
            step.solver_options = {}
    status = "not run"
    for attempt, options in enumerate((SOLVER_OPTIONS, RETRY_OPTIONS)):
        try:
            raw = chain.solve_via_data(problem, data, False, False, dict(options))
        except (cp.error.SolverError, ValueError) as exc:
            status = f"a failure ({exc})"
            continue
        status = str(raw.status)
        if status not in ("Solved", "AlmostSolved"):
            continue
        primal, dual = float(raw.obj_val), float(raw.obj_val_dual)
        gap = abs(primal - dual) / max(1.0, abs(primal))
        if status == "AlmostSolved" and not gap <= GAP_TOL:
            status += f" with a relative gap of {gap:.1e}"
            continue
        with warnings.catch_warnings():  # cvxpy's "may be inaccurate": checked here
            warnings.simplefilter("ignore", UserWarning)
            problem.unpack_results(raw, chain, inverse)
        try:
            return attempt, _check_solution(problem)
        except SolveError as exc:
            status = f"{status} but {exc}"
    raise SolveError(f"{what}: Clarabel ended with {status}, not solved (twice)")


def _check_solution(problem: Any) -> float:
    """SolveError unless the constraints' residuals cannot have moved the optimum.

    The plant is open-loop unstable, so a solution whose dynamics hold only to Clarabel's
    relative feasibility tolerance can sit measurably below the true optimum (seen: 1 %,
    with unscaled variables and 1e-7 rad of residual, reported ``optimal``). To first order
    the residuals r move the optimum by at most Σ |λ|·|r| (λ the constraints' multipliers);
    that must be at most :data:`RESIDUAL_EFFECT` of the objective, and no residual above
    :data:`RESIDUAL_TOL`. The programs are scaled (torque and w over their bounds, θ2 in
    degrees, the objective in degrees of RMS) so that they are far below both.
    """
    worst, effect = 0.0, 0.0
    for c in problem.constraints:
        violation = np.asarray(c.violation(), dtype=np.float64)
        worst = max(worst, float(np.max(violation, initial=0.0)))
        dual = c.dual_value
        if dual is not None:
            effect += float(np.sum(np.abs(np.asarray(dual, dtype=np.float64)) * violation))
    scale = max(1.0, abs(float(problem.value)))
    if not (worst <= RESIDUAL_TOL and effect <= RESIDUAL_EFFECT * scale):  # NaN too
        raise SolveError(
            f"the solution's residuals (largest {worst:.1e}, first-order effect "
            f"{effect:.1e} on an objective of {problem.value:.4g}) are too large"
        )
    return effect / scale


def tracking_bound(
    episode: OperatorEpisode,
    structure: str,
    plant: Plant,
    lean_deg: float = 1.0,
    magnets: str = "free",
    tree: bool | None = None,
) -> BoundResult:
    """The lower bound on one episode's RMS tracking under an information structure.

    Parameters
    ----------
    episode : OperatorEpisode
    structure : {"clairvoyant", "no-preview", "command"}
    plant : Plant
    lean_deg : float
        The lean bound on |θ2| after the settling time, deg (the protocol's: 1°).
    magnets : {"free", "off"}
        ``free``: w within ±w_max (a relaxation, a bound); ``off``: w ≡ 0 (not a bound).
    tree : bool, optional
        Over the sign tree's siblings (default: yes, except for ``clairvoyant``, which is
        then on the episode itself).

    Returns
    -------
    BoundResult

    Raises
    ------
    ValueError
        On an unknown structure or magnet model, or a lean bound not in (0, θ2_lim).
    SolveError
        When a program is not solved to optimality.
    """
    import cvxpy as cp

    from furuta_gym.metrics import EpisodeTrace, episode_metrics

    if structure not in STRUCTURES:
        raise ValueError(f"unknown structure {structure!r}; valid: {', '.join(STRUCTURES)}")
    if magnets not in MAGNETS:
        raise ValueError(f"unknown magnets {magnets!r}; valid: {', '.join(MAGNETS)}")
    lean = math.radians(lean_deg)
    if not (math.isfinite(lean) and 0.0 < lean < plant.theta2_limit):
        raise ValueError(
            f"the lean bound must be in (0, {math.degrees(plant.theta2_limit):.2f})°, "
            f"got {lean_deg!r}"
        )
    on_tree = structure != "clairvoyant" if tree is None else tree
    branches = sign_tree(episode) if on_tree else [_real_branch(episode)]
    T, settle, D = episode.steps, plant.settle, plant.reaction
    w_steady = magnet_bound(plant.config, lean) if magnets == "free" else 0.0
    w_transient = magnet_bound(plant.config, plant.theta2_limit) if magnets == "free" else 0.0
    w_max = np.where(np.arange(1, T + 1) <= settle, w_transient, w_steady)
    th2_max = np.where(np.arange(1, T + 1) <= settle, plant.theta2_limit, lean) * _DEG
    Phi, G = plant.Phi, plant.G

    lag_u = D if structure == "command" else 0

    def inputs(group: list[Branch], lag: int) -> tuple[list[Any], list[Any]]:
        """Each branch's input sequence (T,) built from shared pieces, and the pieces.

        Piece j covers the steps m with k_j + lag < m ≤ k_{j+1} + lag (index m − 1) and
        depends on the signs of the jumps before it: branches with the same signs up to
        jump j share it. Sharing the variable itself (rather than equating copies) keeps
        the program free of redundant rows.
        """
        cuts = [0] + [min(int(k) + lag, T) for k in episode.jumps.tolist()] + [T]
        pieces: dict[tuple[int, tuple[int, ...]], Any] = {}
        out = []
        for br in group:
            parts = []
            for j in range(len(cuts) - 1):
                if cuts[j + 1] > cuts[j]:
                    key = (j, br.signs[:j])
                    if key not in pieces:
                        pieces[key] = cp.Variable(cuts[j + 1] - cuts[j])
                    parts.append(pieces[key])
            out.append(parts[0] if len(parts) == 1 else cp.hstack(parts))
        return out, list(pieces.values())

    def program(group: list[Branch], coupled: bool) -> tuple[Any, list[Any]]:
        V, v_pieces = inputs(group, lag_u)  # torque / torque_limit
        W, w_pieces = inputs(group, D)  # w / w_max (w_max 0: fixed at 0)
        cons = [cp.abs(piece) <= 1.0 for piece in v_pieces + w_pieces]
        X = []
        objective: Any = 0
        for br, v, w in zip(group, V, W, strict=True):
            x = cp.Variable((T + 1, 4))
            cons += [
                x[0] == episode.x0,
                x[1:]
                == x[:-1] @ Phi.T
                + cp.outer(plant.torque_limit * v, G[:, 0])
                + cp.outer(cp.multiply(w_max, w), G[:, 1]),
                cp.abs(_DEG * x[1:, 2]) <= th2_max,
            ]
            err = (_DEG / math.sqrt(T)) * (x[1:, 0] - br.target)  # RMS = its norm, deg
            # One branch: its sum of squares (the same minimizer, solved more accurately);
            # several: the expected norm, a lower bound on the expected RMS itself.
            objective += br.probability * (cp.norm(err) if coupled else cp.sum_squares(err))
            X.append(x)
        return cp.Problem(cp.Minimize(objective), cons), [X, V, W]

    start = time.perf_counter()
    coupled = structure != "clairvoyant" and len(branches) > 1
    what = f"episode seed {episode.seed}, {structure}, lean {lean_deg:g}°, magnets {magnets}"
    if coupled:
        problem, (X, V, W) = program(branches, True)
        retries, effect = _solve(problem, what)
    else:
        X, V, W, retries, effect = [], [], [], 0, 0.0
        for br in branches:
            problem, (x, v, w) = program([br], False)
            tries, residual = _solve(problem, what)
            retries += tries
            effect = max(effect, residual)
            X += x
            V += v
            W += w
    elapsed = time.perf_counter() - start

    rms, steady_max, states, torques, ws = [], 0.0, [], [], []
    for br, x, v, w in zip(branches, X, V, W, strict=True):
        xs = np.asarray(x.value)
        u = plant.torque_limit * np.asarray(v.value)
        wv = w_max * np.asarray(w.value)
        metrics = episode_metrics(
            EpisodeTrace(
                dt=plant.dt,
                state=xs[1:],
                command=np.zeros(T),
                target=br.target,
                torque=u,
                w=wv,
                terminated=False,
                torque_limit=plant.torque_limit,
                horizon=T,
                theta2_limit=plant.theta2_limit,
            )
        )
        rms.append(metrics["rms_tracking"])
        if T > settle:
            steady_max = max(steady_max, metrics["steady_max_theta2"])
        states.append(xs)
        torques.append(u)
        ws.append(wv)
    probabilities = [br.probability for br in branches]
    return BoundResult(
        rms_tracking=float(np.dot(probabilities, rms)),
        branches=rms,
        probabilities=probabilities,
        steady_max_theta2=steady_max,
        solve_time=elapsed,
        retries=retries,
        residual_effect=effect,
        states=states,
        torque=torques,
        w=ws,
    )


def linearization_check(result: BoundResult, plant: Plant) -> dict[str, float]:
    """How far the nonlinear model (6), (7') is from the linear one along a bound's optimum.

    Returns the largest |θ̈1| and |θ̈2| of the linear model along the first branch's steps
    inside the lean bound (after the settling time), rad/s², and the largest differences of
    the nonlinear model's (:func:`~furuta_gym.dynamics.state_derivative`, the magnets as
    the torque m g l_cg w) from them.
    """
    from baselines.loop import plant_model
    from furuta_gym.dynamics import state_derivative

    A4, Bu, Bw = plant_model(plant.config)
    held = slice(plant.settle, None)  # the steps inside the lean bound (t > 1 s)
    x = result.states[0][:-1][held]
    u, w = result.torque[0][held], result.w[0][held]
    linear = x @ A4.T + np.outer(u, Bu[:, 0]) + np.outer(w, Bw[:, 0])
    params = plant.config.params
    nonlinear = state_derivative(params, x, u, params.mgl * w)
    diff = np.abs(nonlinear - linear)
    return {
        "max_accel1": float(np.max(np.abs(linear[:, 1]))),
        "max_accel2": float(np.max(np.abs(linear[:, 3]))),
        "max_diff1": float(np.max(diff[:, 1])),
        "max_diff2": float(np.max(diff[:, 3])),
    }


def study(
    episodes: int,
    structures: Sequence[str] = STRUCTURES,
    leans: Sequence[float] = (1.0,),
    magnets: str = "free",
    progress: bool = False,
) -> dict[str, Any]:
    """The bounds over the first ``episodes`` nominal operator episodes.

    Returns a JSON-able dict: per lean bound and structure, the mean over the episodes of
    the bound (deg; the board's ``rms_tracking`` is the mean of per-episode RMS), its
    ratio to ``hinf``'s 16.7°, the per-episode values, the largest steady lean and the
    solve time; ``clairvoyant`` is given both on the episodes themselves and over the
    siblings of the tree when a tree structure is asked for; plus the linearization check
    of the clairvoyant optimum at the first lean bound.
    """
    eps, plant = operator_episodes(episodes)
    rows = []
    check: dict[str, float] | None = None
    columns: list[tuple[str, str, bool]] = []
    for s in structures:
        if s == "clairvoyant":
            columns.append(("clairvoyant", s, False))
        else:
            columns.append((s, s, True))
    if any(tree for _, _, tree in columns) and "clairvoyant" in structures:
        columns.insert(1, ("clairvoyant (siblings)", "clairvoyant", True))
    for lean in leans:
        for label, structure, tree in columns:
            values, steady, elapsed, retries, effect = [], 0.0, 0.0, 0, 0.0
            for ep in eps:
                res = tracking_bound(ep, structure, plant, lean, magnets, tree=tree)
                values.append(res.rms_tracking)
                steady = max(steady, res.steady_max_theta2)
                elapsed += res.solve_time
                retries += res.retries
                effect = max(effect, res.residual_effect)
                if check is None and structure == "clairvoyant" and not tree:
                    check = linearization_check(res, plant)
                if progress:
                    print(
                        f"  lean {lean:g}°, {label}, seed {ep.seed}: {res.rms_tracking:.2f}°",
                        file=sys.stderr,
                        flush=True,
                    )
            mean = float(np.mean(values))
            rows.append(
                {
                    "lean_deg": lean,
                    "structure": label,
                    "mean_rms_tracking": mean,
                    "ratio_to_hinf": mean / HINF_TRACKING,
                    "episodes": [round(v, 4) for v in values],
                    "steady_max_theta2": steady,
                    "solve_time": elapsed,
                    "retries": retries,
                    "residual_effect": effect,
                }
            )
    return {
        "episodes": episodes,
        "seeds": [ep.seed for ep in eps],
        "magnets": magnets,
        "w_max_mrad": {
            str(lean): 1e3 * magnet_bound(plant.config, math.radians(lean)) for lean in leans
        },
        "hinf": HINF_TRACKING,
        "target": TARGET_RATIO * HINF_TRACKING,
        "rows": rows,
        "linearization": check,
    }


def format_table(result: dict[str, Any]) -> str:
    """The study as a Markdown table, one row per lean bound and structure."""
    lines = [
        f"Lower bound on the operator's RMS tracking, {result['episodes']} nominal operator "
        f"episode(s), magnets {result['magnets']} (hinf {result['hinf']:g}°, target "
        f"{result['target']:.1f}°)",
        "",
        "| lean bound | information | mean RMS tracking | × hinf | below 13.4° | steady max θ2 "
        "| accuracy |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in result["rows"]:
        below = "yes" if row["mean_rms_tracking"] < result["target"] else "no"
        lines.append(
            f"| {row['lean_deg']:g}° | {row['structure']} | {row['mean_rms_tracking']:.2f}° | "
            f"{row['ratio_to_hinf']:.3f} | {below} | {row['steady_max_theta2']:.3f}° | "
            f"{row['residual_effect']:.0e} |"
        )
    lin = result.get("linearization")
    if lin:
        lines += [
            "",
            "Linearization along the clairvoyant optimum (first episode, t > 1 s): the nonlinear "
            f"model's accelerations differ by at most {lin['max_diff1']:.2e} rad/s² (disk, "
            f"largest {lin['max_accel1']:.2f}) and {lin['max_diff2']:.2e} rad/s² (pendulum, "
            f"largest {lin['max_accel2']:.2f}).",
        ]
    return "\n".join(lines)


def _floats(text: str, what: str) -> list[float]:
    from experiments.errors import UsageError

    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise UsageError(f"{what} must be comma-separated numbers, got {text!r}") from None
    if not values:
        raise UsageError(f"{what} must name at least one value")
    return values


def main(argv: list[str] | None = None) -> int:
    """``python -m experiments.studies.tracking_bound``; returns the exit status."""
    from experiments.errors import UsageError
    from furuta_gym.metrics import HELD_DEG, THETA2_LIMIT

    parser = argparse.ArgumentParser(
        prog="python -m experiments.studies.tracking_bound", description=__doc__.splitlines()[0]
    )
    parser.add_argument(
        "--episodes", type=int, default=50, help="nominal operator episodes (default 50)"
    )
    parser.add_argument(
        "--lean",
        default=f"{HELD_DEG:g}",
        help="lean bounds after the settling time, deg, comma-separated (default: held's 1)",
    )
    parser.add_argument(
        "--structures",
        default=",".join(STRUCTURES),
        help=f"information structures, comma-separated (default {','.join(STRUCTURES)})",
    )
    parser.add_argument("--magnets", default="free", help="free (the bound) or off (w = 0)")
    parser.add_argument("--json", metavar="FILE", help="also write the result as JSON")
    parser.add_argument("--progress", action="store_true", help="a line per solve on stderr")
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    try:
        if args.episodes < 1:
            raise UsageError(f"--episodes must be at least 1, got {args.episodes}")
        from experiments.protocol.scenarios import OPERATOR, check_episode_count

        try:
            check_episode_count([OPERATOR], args.episodes)
        except ValueError as exc:
            raise UsageError(str(exc)) from None
        leans = _floats(args.lean, "--lean")
        limit = math.degrees(THETA2_LIMIT)
        for lean in leans:
            if not (math.isfinite(lean) and 0.0 < lean < limit):
                raise UsageError(f"--lean values must be in (0, {limit:.2f}) deg, got {lean:g}")
        structures = [s.strip() for s in args.structures.split(",") if s.strip()]
        bad = [s for s in structures if s not in STRUCTURES]
        if bad or not structures:
            raise UsageError(
                f"--structures: unknown {bad or args.structures!r}; valid: {', '.join(STRUCTURES)}"
            )
        if args.magnets not in MAGNETS:
            raise UsageError(f"--magnets must be one of {', '.join(MAGNETS)}, got {args.magnets!r}")
        if args.json:
            from furuta_gym.runinfo import check_output_path

            try:
                check_output_path(args.json)
            except (ValueError, OSError) as exc:
                raise UsageError(f"--json: {exc}") from None
    except UsageError as exc:
        print(f"tracking_bound: error: {exc}", file=sys.stderr)
        return 2
    try:
        result = study(args.episodes, structures, leans, args.magnets, progress=args.progress)
    except SolveError as exc:
        print(f"tracking_bound: error: {exc}", file=sys.stderr)
        return 1
    print(format_table(result))
    if args.json:
        from furuta_gym.runinfo import atomic_write_json

        atomic_write_json(args.json, result)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
