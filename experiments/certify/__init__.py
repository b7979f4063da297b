"""Certificates: what can be proved or measured of a policy's closed loop.

What this room holds: the linear certificates of any policy (stability, margins, the
H∞ norm; :mod:`~experiments.certify.certificates`), the paper's claims checked
(:mod:`~experiments.certify.claims`) and the settling time and sampled region of
attraction (:mod:`~experiments.certify.roa`).

What it may import: :mod:`experiments.run`, :mod:`experiments.protocol`,
:mod:`experiments.errors` and the packages below experiments.
"""
