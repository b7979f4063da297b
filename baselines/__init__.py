"""baselines: the classical controllers the learned agents are compared with.

What this room holds: the paper's H∞-LMI synthesis and certificate (:mod:`~baselines.hinf`,
:mod:`~baselines.norms`), its observer-based controller (16) and the disturbance observer
(17), LQR, the delay-robust designs (:mod:`~baselines.lqg`, :mod:`~baselines.hinf_pole`,
:mod:`~baselines.hinf_delay`), the swing-up controller, the env's discrete linear loop
with its certificate (:mod:`~baselines.loop`), and the committed design matrices every
policy runs, the same bits on every BLAS kernel (:mod:`~baselines.designs`). Every
controller is a :class:`furuta_gym.policy.Policy` (``predict``/``reset`` on the envs'
observations).

What it may import: :mod:`furuta_gym` only (checked by ``lint-imports`` and
tests/test_imports.py).
"""
