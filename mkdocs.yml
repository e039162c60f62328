# The documentation site: mkdocs build --strict (CI builds it so: every link, anchor and
# API reference must resolve). pip install '.[docs]' installs what it needs.
site_name: quadcosim
site_description: Admittance control for physical human-quadcopter interaction, as FMI co-simulation
repo_url: https://github.com/quadcosim/quadcosim
docs_dir: docs
strict: true
hooks:
  - docs/package_tree.py
exclude_docs: |
  package_tree.py

theme:
  name: readthedocs

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The model:
      - Equations and conventions: model.md
      - The figures, panel by panel: figures.md
      - What the experiments show: results.md
  - Using it:
      - Experiments and parameters: experiments.md
      - Running experiments: running.md
      - What is refused: refused.md
      - Sweeps: sweeps.md
      - The web page: app.md
      - Swapping blocks: swapping.md
      - Other tools: other-tools.md
  - How it works:
      - The master algorithm: master.md
      - The FMUs' internals: internals.md
      - The native FMUs: native.md
      - Performance: performance.md
  - API reference: api.md
  - References: references.md

validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

markdown_extensions:
  - toc:
      permalink: true
  - tables
  - admonition
  - pymdownx.superfences

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          # The package as installed, laid out from the repository's folders by the hook
          # docs/package_tree.py (an editable install joins them only at import time).
          paths: [.package-tree]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            heading_level: 3
            members_order: source
            filters: ["!^_"]
