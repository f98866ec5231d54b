# The documentation site: `mkdocs build --strict` (extra `docs`), run by .ci/run, fails on a
# broken link, a missing page or an unresolved API reference.
site_name: heave_gym
site_description: A Gymnasium environment and learning benchmark for an offshore hydraulic crane
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Environments: environments.md
  - The benchmark: benchmark.md
  - The baseline: baselines.md
  - Training: training.md
  - Safe loading: safe-loading.md
  - Model: model.md
  - RL protocol: protocol.md
  - Architecture: architecture.md
  - How-tos: howto.md
  - Validation: validation.md
  - Speed: speed.md
  - API reference: api.md
exclude_docs: |
  _hooks/
hooks:
  - docs/_hooks/environments.py
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: info
    unrecognized_links: warn
markdown_extensions:
  - tables
  - toc:
      permalink: true
      # GitHub's anchors (the docs are also read on the forge): no collapsing of "--"
      slugify: !!python/object/apply:pymdownx.slugs.slugify {kwds: {case: lower}}
  - admonition
  - pymdownx.superfences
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
            # read live: the env's docstring is assembled from the layout tables at import
            force_inspection: true
