"""Issue 17's figures: the delay-robust designs against ``hinf`` and ``lqr``, same episodes.

For each policy: the certificate (``furuta certify``'s γ-free figures: stability, ‖T_zω‖∞,
delay margin) and, in simulation, the operator scenario at 0-40 ms of measurement delay
plus the Monte Carlo scenario, with the fall rate, the "held" rate (no fall and |θ2| < 1°
after the settling time: no limit cycle), the RMS tracking and the RMS torque. Every
policy plays the same episodes (the scenarios' seeds).

Run (about 10 minutes for five policies on one core)::

    nice -n 10 python -m experiments.studies.delay_designs --out delay_designs.json

The delays of 30 and 40 ms are levels beyond the ``delay`` family of
:mod:`experiments.protocol.scenarios` (0-20 ms): the operator scenario with
``measurement_delay`` = 3 and 4.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from collections.abc import Sequence

import numpy as np

POLICIES = ("hinf", "lqr", "lqg", "hinf-pole", "hinf-delay")
DELAYS_MS = (0, 10, 20, 30, 40)


def scenarios(episodes: int | None) -> list:
    """The operator scenario at each delay of :data:`DELAYS_MS`, and Monte Carlo.

    With ``episodes``, every scenario plays that many episodes.
    """
    from experiments.protocol.scenarios import get_scenario

    op = get_scenario("operator")
    out = []
    for ms in DELAYS_MS:
        options = {**op.options, "measurement_delay": ms // 10} if ms else dict(op.options)
        out.append(dataclasses.replace(op, name=f"operator@{ms}ms", options=options))
    out.append(get_scenario("montecarlo"))
    if episodes:
        out = [dataclasses.replace(s, episodes=episodes) for s in out]
    return out


def measure(policies: Sequence[str], episodes: int | None = None) -> dict:
    """Each policy's certificate on FurutaHold-v0 and its simulated figures on :func:`scenarios`."""
    import gymnasium as gym

    import furuta_gym  # noqa: F401
    from experiments.certify.certificates import certify_policy
    from experiments.run.rollout import evaluate, parse_policy

    out: dict = {"policies": {}}
    env = gym.make("FurutaHold-v0")
    for name in policies:
        cert = certify_policy(name, env)
        out["policies"][name] = {
            "certificate": {
                k: cert.as_dict()[k]
                for k in ("stable", "hinf_norm", "delay_margin_steps", "delay_margin_s")
            }
            | {"spectral_radius_by_delay": cert.spectral_radius_by_delay},
            "sim": {},
        }
    env.close()
    sets = evaluate([parse_policy(p) for p in policies], scenarios(episodes), progress=True)
    for s in sets:
        m = s.metrics
        row = {
            "episodes": len(s.episode),
            "fell": float(np.mean(m["fell"])),
            "held": float(np.mean(m["held"])),
            "rms_tracking_deg": _nanmean(m["rms_tracking"]),
            "rms_torque": _nanmean(m["rms_torque"]),
        }
        out["policies"][s.policy]["sim"][s.scenario] = row
    return out


def _nanmean(x: np.ndarray) -> float | None:
    x = np.asarray(x, dtype=float)
    return float(np.nanmean(x)) if np.any(np.isfinite(x)) else None


def table(result: dict) -> str:
    """The Markdown table of :func:`measure`'s result."""
    lines = []
    head = "| policy | stable | ‖T_zω‖∞ | delay margin | "
    head += " | ".join(f"{ms} ms: fell / held / track ° / torque" for ms in DELAYS_MS)
    head += " | montecarlo: fell / held |"
    lines.append(head)
    lines.append("|" + " --- |" * (5 + len(DELAYS_MS)))
    for name, r in result["policies"].items():
        c = r["certificate"]
        norm = "–" if c["hinf_norm"] is None else f"{c['hinf_norm']:.3g}"
        dm = c["delay_margin_steps"]
        ms = "" if c["delay_margin_s"] is None else f" ({1e3 * c['delay_margin_s']:.1f} ms)"
        cells = [name, str(c["stable"]), norm, f"{dm} steps{ms}"]
        for d in DELAYS_MS:
            s = r["sim"][f"operator@{d}ms"]
            track = "–" if s["rms_tracking_deg"] is None else f"{s['rms_tracking_deg']:.1f}"
            torque = "–" if s["rms_torque"] is None else f"{s['rms_torque']:.4f}"
            cells.append(f"{s['fell']:.2f} / {s['held']:.2f} / {track} / {torque}")
        mc = r["sim"]["montecarlo"]
        cells.append(f"{mc['fell']:.2f} / {mc['held']:.2f}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Measure the delay-robust designs and print the table (``--out``: also as JSON)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", action="append", help=f"default: {', '.join(POLICIES)}")
    parser.add_argument("--episodes", type=int, default=None, help="per scenario")
    parser.add_argument("--out", help="write the figures as JSON")
    args = parser.parse_args(argv)
    result = measure(args.policy or POLICIES, args.episodes)
    from furuta_gym.runinfo import atomic_write_json, provenance

    result["provenance"] = provenance()
    print(table(result))
    if args.out:
        atomic_write_json(args.out, json.loads(json.dumps(result, allow_nan=False)))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
