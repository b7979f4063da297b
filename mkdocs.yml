# The API reference site: `make docs` builds it with `mkdocs build --strict` into build/site/.
# Its pages are docs/site/ (Markdown that reads on GitHub too); the CLI page, the README's
# sections and the env docstrings are put in at build time by docs/site/hooks.py, so none of
# them is a copy that can drift.
site_name: furuta-gym
site_description: The Furuta pendulum with magnetic navigation commands, its H∞-LMI baseline and learned agents.
docs_dir: docs/site
site_dir: build/site
strict: true
use_directory_urls: false  # the built site browses from the file system too
exclude_docs: |
  *.py
  __pycache__/
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
hooks:
  - docs/site/hooks.py
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            extensions:
              - docs/site/griffe_furuta.py:FurutaDocs
            show_submodules: true
            show_source: false
            show_root_heading: false
            members_order: source
            filters: ["!^_"]  # private members and dunders (the project's own API only)
            show_if_no_docstring: true
            merge_init_into_class: true
nav:
  - Getting started: index.md
  - Environments: environments.md
  - Physics: physics.md
  - Baselines: baselines.md
  - Training: training.md
  - Leaderboard: leaderboard.md
  - Protocol: protocol.md
  - Distributed runs: distributed.md
  - Deploy: deploy.md
  - Play and speed: play.md
  - Reproducibility: reproducibility.md
  - Files, limits and exit codes: files.md
  - Tests: tests.md
  - Layout: layout.md
  - CLI: cli.md
  - API:
      - furuta_gym: api/furuta_gym.md
      - baselines: api/baselines.md
      - agents: api/agents.md
      - experiments: api/experiments.md
      - benchmarks: api/benchmarks.md
