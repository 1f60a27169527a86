# The documentation: a guide (docs/*.md) and an API reference built from the docstrings
# (mkdocstrings). CI builds it with --strict: a warning (a broken link, a reference to a name that
# does not exist) fails the build.  Build it with:
#   pip install -e ".[docs]" && mkdocs build --strict
site_name: tracker
site_description: Geometric path tracking with non-redundant manipulators by speed-ratio control
repo_name: tracker
docs_dir: docs
strict: true
theme:
  name: material
  features: [navigation.sections, content.code.copy]
markdown_extensions:
  - admonition
  - tables
  - toc: {permalink: true}
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets: {base_path: ["."], check_paths: true}
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
nav:
  - Home: index.md
  - Guide:
      - Full pose: pose.md
      - Speed: speed.md
      - In a loop: control.md
      - Robots that work: robots.md
  - API reference:
      - Packages: reference/packages.md
      - Chains: reference/chains.md
      - Paths: reference/paths.md
      - Speed ratios: reference/ratios.md
      - Tracking: reference/tracking.md
      - Full pose: reference/pose.md
      - Timing: reference/timing.md
      - Control and simulation: reference/control.md
      - Viewer and figures: reference/viewer.md
      - Errors: reference/errors.md
  - Changelog: changelog.md
