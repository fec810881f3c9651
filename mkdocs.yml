site_name: jaxsusp
site_description: Differentiable suspension kinematics & compliance (K&C) analysis in JAX
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - navigation.indexes
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      primary: indigo
      toggle: {icon: material/brightness-7, name: dark mode}
    - scheme: slate
      primary: indigo
      toggle: {icon: material/brightness-4, name: light mode}

# Build scripts, figure scripts and their data are not pages.
exclude_docs: |
  _gen/
  *.py

validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

extra_css:
  - stylesheets/extra.css

hooks:
  - docs/_gen/hooks.py

plugins:
  - search
  - gen-files:
      scripts:
        - docs/_gen/pages.py
  - mkdocs-jupyter:
      include: ["notebooks/*.ipynb"]
      execute: false
      include_source: true
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: sphinx
            show_source: false
            show_signature_annotations: false
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
            merge_init_into_class: true

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.details
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Concepts:
      - Conventions: concepts/conventions.md
      - The compliance matrix: concepts/how-it-is-computed.md
      - Characteristic values and the two steering axes: concepts/steering-axes.md
      - K&C outputs: concepts/kc-outputs.md
      - Eq. 10 and 15: concepts/eq10-15.md
      - The model: concepts/model.md
  - How-to guides:
      - The Python API: guides/python-api.md
      - Sweeps and load cases: guides/sweeps.md
      - Optimisation: guides/optimisation.md
      - Design of experiments: guides/doe.md
      - Fitting to rig data: guides/fitting.md
      - Sensitivities: guides/sensitivities.md
      - Seeing the axle: guides/views.md
      - Chrono import: guides/chrono.md
      - Templates and writing one: guides/templates.md
      - Reproducing the paper: guides/paper.md
  - Notebooks:
      - notebooks/index.md
      - Quick start: notebooks/01_quickstart.ipynb
      - Kinematic vs elastic axis: notebooks/02_kinematic_vs_elastic_axis.ipynb
      - Hardpoint sensitivity: notebooks/03_hardpoint_sensitivity.ipynb
      - Optimisation: notebooks/04_optimisation.ipynb
      - Fitting: notebooks/05_fitting.ipynb
  - Reference:
      - Python API: reference/api.md
      - Templates: reference/templates.md
      - Config files: reference/config.md
      - Outputs: reference/outputs.md
      - Commands: reference/cli.md
  - Verification: verification.md
  - Benchmarks: benchmarks.md
  - Architecture: architecture.md
  - Limitations: limitations.md
  - Changelog: changelog.md
