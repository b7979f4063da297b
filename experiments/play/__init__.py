"""``furuta play``: drive the pendulum's magnets from the keyboard in real time.

What this room holds: the window, its keys, session and recording
(:mod:`~experiments.play.window`).

What it may import: the rooms below it (report, certify, run, protocol, errors) and the
packages below experiments.
"""
