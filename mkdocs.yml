# The documentation site: `make docs` builds it into build/site (warnings are errors).
site_name: fosmc
site_description: Fractional-order fixed-time sliding-mode control of Euler-Lagrange systems
docs_dir: docs
site_dir: build/site
theme:
  name: readthedocs
  highlightjs: false  # the theme loads highlight.js from a CDN: the site must work offline
nav:
  - Home: index.md
  - How a run flows: architecture.md
  - Controllers: controllers.md
  - Classic baselines: baselines.md
  - Fractional operators: fractional.md
  - Reproducing the paper: reproduction.md
  - Your own robot: own-robot.md
  - Running on a real arm: real-arm.md
  - Faults and friction: faults.md
  - On the robot (C export): deploy.md
  - Config keys: configs.md
  - References: references.md
  - Studies: studies.md
  - Result files: results.md
  - Performance: performance.md
  - API reference:
      - Overview: api/index.md
      - Configs (fosmc.config): api/config.md
      - Building and running: api/run.md
      - Many runs (fosmc.many): api/many.md
      - Results and metrics: api/results.md
      - Control laws: api/controllers.md
      - Models and plants: api/models.md
      - Fractional operators: api/fractional.md
      - Real-time controller: api/realtime.md
      - Studies, tuning, experiments: api/studies.md
      - Errors: api/errors.md
hooks:
  - mkdocs_hooks.py
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            show_signature_annotations: false
            separate_signature: true
markdown_extensions:
  - toc:
      permalink: true
  - tables
  - fenced_code
  - pymdownx.arithmatex:  # $...$ and $$...$$ as LaTeX, rendered by KaTeX (docs/assets/katex, make docs-assets)
      generic: true
extra_javascript:
  - assets/katex/katex.min.js
  - assets/katex/contrib/auto-render.min.js
  - assets/katex-init.js
extra_css:
  - assets/katex/katex.min.css
  - assets/fosmc.css
