"""Issue 24's seed gate: the criteria on crafted episodes, and on played ones."""

from __future__ import annotations

import math

import numpy as np
import pytest

from experiments.protocol.records import EpisodeSet, PolicySpec
from experiments.studies import seed_gate
from experiments.studies.seed_gate import gate, scenarios


def _set(scenario, n, fell=0, navigated=1.0, tracking=15.0, source="run0"):
    f = np.zeros(n)
    f[:fell] = 1.0
    track = np.full(n, tracking)
    track[:fell] = np.nan  # a survivor metric
    nav = np.zeros(n)
    nav[fell : fell + round(navigated * (n - fell))] = 1.0
    return EpisodeSet(
        scenario=scenario,
        policy="agent",
        source=source,
        train_seed=0,
        episode=np.arange(n),
        seed=np.arange(n),
        steps=np.full(n, 2000),
        metrics={"fell": f, "navigated": nav, "rms_tracking": track, "rms_torque": track / 5e3},
    )


def _played(**changes):
    """A source that passes, with the named scenarios replaced."""
    sets = {
        "hold": _set("hold", 50),
        "pulses": _set("pulses", 20),
        "operator": _set("operator", 50),
        "montecarlo": _set("montecarlo", 100),
        "w0@-100%": _set("w0@-100%", 20, tracking=19.0),
        "delay@40ms": _set("delay@40ms", 20, tracking=14.0),
    }
    sets.update(changes)
    return list(sets.values())


class _Named:
    def __init__(self, name):
        self.name = name


NAMES = [_Named(n) for n in ("hold", "pulses", "operator", "montecarlo", "w0@-100%", "delay@40ms")]


def test_a_source_meeting_every_criterion_passes():
    (v,) = gate(_played(), NAMES)
    assert v.passed and v.failures == []
    assert v.falls == {"hold": (0, 50), "pulses": (0, 20), "operator": (0, 50)}
    assert v.tracking == 15.0 and v.sweep_worst == "w0@-100%"
    assert v.torque == pytest.approx(0.003) and v.mc_navigated == 1.0
    assert v.sweep_ratio == pytest.approx(19.0 / 15.0)
    assert v.to_json()["passed"] is True


@pytest.mark.parametrize(
    ("changes", "failure"),
    [
        ({"pulses": _set("pulses", 20, fell=1)}, "nominal fall"),
        ({"montecarlo": _set("montecarlo", 100, fell=2)}, "MC falls"),
        ({"operator": _set("operator", 50, navigated=0.88)}, "navigated"),
        ({"w0@-100%": _set("w0@-100%", 20, tracking=19.6)}, "sweeps"),  # 1.307×
        ({"delay@40ms": _set("delay@40ms", 20, fell=1, tracking=10.0)}, "sweeps"),
    ],
)
def test_each_criterion_fails_alone(changes, failure):
    (v,) = gate(_played(**changes), NAMES)
    assert v.failures == [failure]
    assert "FAIL (" + failure + ")" in seed_gate.format_table([v])


def test_a_fall_on_a_sweep_level_is_worse_than_any_tracking_and_one_mc_fall_is_allowed():
    (v,) = gate(
        _played(
            montecarlo=_set("montecarlo", 100, fell=1),
            **{"delay@40ms": _set("delay@40ms", 20, fell=1, tracking=10.0)},
        ),
        NAMES,
    )
    assert v.mc_falls == (1, 100)
    assert v.sweep_ratio == math.inf and v.sweep_worst == "delay@40ms" and v.sweep_falls == 1
    assert v.to_json()["sweep_ratio"] is None
    assert v.failures == ["sweeps"]


def test_every_source_is_judged_alone_and_a_missing_scenario_is_refused():
    sets = _played() + [
        _set(s.name, 20, source="run1", fell=1 if s.name == "hold" else 0) for s in NAMES
    ]
    verdicts = gate(sets, NAMES)
    assert [(v.source, v.passed) for v in verdicts] == [("run0", True), ("run1", False)]
    with pytest.raises(ValueError, match="montecarlo"):
        gate([s for s in _played() if s.scenario != "montecarlo"], NAMES)


def test_the_gate_plays_the_quick_sweep_and_the_delay_family():
    names = [s.name for s in scenarios()]
    assert names[:3] == ["hold", "pulses", "operator"] and "montecarlo" in names
    assert "w0@-100%" in names and "delay@40ms" in names and "delay@10ms" in names
    assert len(names) == len(set(names))


class _Biased:
    """lqg-track with a constant torque bias: it holds, and drags the disk off its target."""

    def __init__(self, env, bias):
        from experiments.run.policies import make_policy

        self.base = make_policy("lqg-track", env)
        self.bias = bias

    def reset(self):
        self.base.reset()

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        action, _ = self.base.predict(obs, episode_start=episode_start)
        return np.clip(action + self.bias, -1.0, 1.0), None


def test_lqg_track_passes_on_played_episodes_and_a_biased_copy_fails():
    import gymnasium as gym

    from experiments.run.rollout import evaluate

    # Two sweep levels lqg-track tracks within 1.3x of its nominal on (its magnets-off level,
    # w0@-100%, is near the bar since its planned reference leaves the pull to the loop).
    chosen = [s for s in scenarios() if s.name in ("hold", "pulses", "operator", "montecarlo")]
    chosen += [s for s in scenarios() if s.name in ("m_w@+150%", "delay@20ms")]
    env = gym.make("FurutaNav-v0")
    specs = [
        PolicySpec("lqg-track", "baseline", ("lqg-track",)),
        PolicySpec.custom("biased", _Biased(env, 0.05)),
    ]
    verdicts = gate(evaluate(specs, chosen, 1, progress=False), chosen)
    assert [v.source for v in verdicts] == ["lqg-track", "biased"]
    base, biased = verdicts
    assert base.passed, base.failures
    # the bias drags the disk off the operator's target: held, but tracking past the 25° bound
    assert biased.failures == ["navigated"] and biased.navigated < 0.9
    assert biased.tracking > base.tracking and biased.sweep_falls == 0


def test_cli_refuses_a_bad_policy_with_exit_2(capsys):
    assert seed_gate.main(["no-such-run", "--no-progress"]) == 2
    assert "no-such-run" in capsys.readouterr().err


def test_the_gate_pins_torch_kernels_first_as_the_furuta_command_does(monkeypatch, capsys):
    """Without the pins an agent played in this process (--jobs 1) ran other kernels than
    in the pinned workers (--jobs 2): a 256-unit policy navigated 0.98 against 1.00."""
    import furuta_gym.determinism as determinism

    calls = []
    monkeypatch.setattr(determinism, "apply", lambda: calls.append("pins"))
    assert seed_gate.main(["no-such-run", "--no-progress"]) == 2
    assert calls == ["pins"]
