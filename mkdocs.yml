# The documentation site (`make docs`: mkdocs build --strict into site/). MkDocs reads its
# configuration only from a file at the repository root, which is why this top-level file exists.
site_name: tenseg-sim
site_description: Collision-free kinematic control of planar tensegrity manipulators in MuJoCo
docs_dir: docs
site_dir: site
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - Using it:
      - Running scenarios: running.md
      - Scenarios: scenarios.md
      - Controllers: controllers.md
      - Testing your controller: testing.md
      - Sweeps and studies: sweeps.md
  - How it works:
      - The closed loop: closed-loop.md
      - The global layer: global-layer.md
      - End-effector path: path-planning.md
      - The step QP: step-qp.md
      - Faults: faults.md
      - Conventions: conventions.md
      - Deviations from the paper: paper-deviations.md
      - The spatial manipulator: spatial.md
  - Measured:
      - Benchmarks: benchmarks.md
      - Performance: performance.md
      - Faults, measured: faults/README.md
  - API reference: api.md
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: google
            docstring_options:
              warn_missing_types: false  # some parameters are typed only in the docstring
            show_source: false
            members_order: source
            show_root_heading: true
            heading_level: 3
validation:
  links:
    not_found: warn
    anchors: warn
