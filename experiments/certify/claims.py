"""The paper's claims as checked results, shared by ``furuta reproduce`` and ``furuta compare``.

:class:`Claim` is one checked claim (what, the measured value, its threshold,
the verdict); :func:`synthesis_claims` checks claims 1-2 of
:mod:`experiments.cli.reproduce`: Theorem 1's LMI (13) on the published model
(10) certifies γ ≤ 0.4, and the paper's K is stable with ‖T_zω‖∞ ≤ 0.4.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Claim", "synthesis_claims"]


@dataclass
class Claim:
    """One checked claim: what, the measured value, the threshold and the verdict."""

    name: str
    text: str
    value: float
    threshold: str
    passed: bool

    def line(self) -> str:
        """The claim as ``furuta reproduce`` prints it: ``[PASS] text: value (threshold)``."""
        mark = "PASS" if self.passed else "FAIL"
        return f"[{mark}] {self.text}: {self.value:.4g} ({self.threshold})"


def synthesis_claims() -> tuple[list[Claim], dict[str, Any]]:
    """Claims 1-2: the LMI synthesis and the paper's gain."""
    from baselines.hinf import CertificateError, SynthesisError, certify, synthesize
    from baselines.paper import PAPER_C1, PAPER_D12, PAPER_GAMMA, PAPER_K
    from furuta_gym.linear import published_model

    A, B1, B2 = published_model()
    claims = []
    record: dict[str, Any] = {}
    try:
        result = synthesize(A, B1, B2, PAPER_C1, PAPER_D12)
        gamma = float(result.gamma)
        record.update(K=result.K.ravel().tolist(), gamma=gamma, hinf_norm=result.hinf_norm)
        gain = ", ".join(f"{k:.4f}" for k in result.K.ravel())
        print(
            f"Theorem 1 on the published model: K = [{gain}], γ = {gamma:.4f}, "
            f"‖T_zω‖∞ = {result.hinf_norm:.4f}"
        )
    except SynthesisError as exc:
        gamma = math.inf
        print(f"Theorem 1 on the published model: no certified gain ({exc.status}: {exc})")
    claims.append(
        Claim(
            "synthesis_gamma",
            "LMI (13) certified γ",
            gamma,
            f"≤ {PAPER_GAMMA}",
            gamma <= PAPER_GAMMA,
        )
    )
    try:
        cert = certify(A, B1, B2, PAPER_C1, PAPER_D12, PAPER_K)
        norm, abscissa = float(cert.hinf_norm), float(cert.spectral_abscissa)
    except CertificateError:
        norm, abscissa = math.inf, math.inf
    poles = np.linalg.eigvals(A + B2 @ PAPER_K)
    record.update(paper_K=PAPER_K.ravel().tolist(), paper_K_norm=norm)
    print(
        f"the paper's K = {PAPER_K.ravel().tolist()}: poles "
        f"{', '.join(f'{p.real:.2f}{p.imag:+.2f}j' for p in sorted(poles, key=lambda p: p.real))}"
    )
    claims.append(
        Claim(
            "paper_K_stable",
            "paper's K: largest closed-loop pole real part (1/s)",
            abscissa,
            "< 0",
            abscissa < 0,
        )
    )
    claims.append(
        Claim(
            "paper_K_norm",
            "paper's K: closed-loop ‖T_zω‖∞",
            norm,
            f"≤ {PAPER_GAMMA}",
            norm <= PAPER_GAMMA,
        )
    )
    return claims, record
