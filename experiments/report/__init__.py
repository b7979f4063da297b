"""The report: results files, tables, figures and media of a comparison.

What this room holds: the report writer (results.json, the leaderboard and tables,
media; :mod:`~experiments.report.writer`, whose JSON Schema is results.schema.json
here), the figure plan (:mod:`~experiments.report.figures`: a typed task per figure,
a renderer per kind, the holding and swing-up parts of a report) and the figures
(:mod:`~experiments.report.plots`).

What it may import: :mod:`experiments.certify`, :mod:`experiments.run`,
:mod:`experiments.protocol`, :mod:`experiments.errors` and the packages below
experiments.
"""
