# The documentation site: `pip install -e ".[docs]"`, then `mkdocs serve` (live) or
# `mkdocs build --strict` (what tests/test_docs.py runs; warnings are errors), from the repository root.
site_name: pinrobust
site_description: Ha–Gilbert (1984) robust tracking control on Pinocchio rigid-body dynamics, with Theorem 2.1's error guarantee computed and checked
# Built-in theme: no extra dependency beyond mkdocs itself.
theme:
  name: readthedocs
  navigation_depth: 3
  highlightjs: true
docs_dir: docs
# the hook is code, not a page: it includes bench/results/*.md in the speed and comparison pages
exclude_docs: |
  _hooks/
hooks:
  - docs/_hooks/bench_tables.py
site_dir: site
strict: true
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The control law: law.md
  - The guarantee and its limits: guarantee.md
  - Task space and your own errors: task-space.md
  - Uncertainty and campaigns: uncertainty.md
  - Identification from logs: identification.md
  - Sampled-data law: sampled-data.md
  - Draft sampled-data certificate: sampled-data-certificate-draft.md
  - Command line, plots, 3-D view: cli.md
  - Controller comparison: comparison.md
  - Speed: speed.md
  - Reliability: reliability.md
  - Dependencies: dependencies.md
  - API reference:
      - Overview: api/index.md
      - Robots: api/robots.md
      - Uncertainty: api/uncertainty.md
      - Identification: api/identification.md
      - Choices of Φ: api/phi.md
      - References and tracking errors: api/references.md
      - Controllers: api/controllers.md
      - Simulation and the guarantee: api/simulation.md
      - Exceptions: api/exceptions.md
      - 3-D view: api/viz.md
  - Scratch checks of the draft: sampled-data-checks/README.md

markdown_extensions:
  - toc:
      permalink: true
  - tables
  - admonition
  - attr_list

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: ["."]
          options:
            # Sphinx roles (:class:`~x.Y`) in the docstrings, shown as code
            extensions:
              - docs/_hooks/rst_roles.py:RstRoles
            docstring_style: google
            docstring_options:
              # Gains such as sigma/omega/theta take a scalar or a per-component array and carry no
              # annotation on purpose; their docstrings give the units instead.
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            merge_init_into_class: true
            show_if_no_docstring: false
            heading_level: 2
