# The documentation site: the pages in docs/ and an API reference generated from the
# docstrings by mkdocstrings. `make docs` builds it with --strict into build/docs.
site_name: sitstand
site_description: Predict human sit-to-stand, unaided and with an assistive device.
docs_dir: docs
site_dir: build/docs
use_directory_urls: false   # the built site opens from the file system too
theme:
  name: readthedocs
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn
nav:
  - Home: index.md
  - Guides:
      - Scenario files: scenarios.md
      - Validation: validation.md
      - Strength and capacity use: strength.md
      - Closed loops: loops.md
      - The sit-down cycle: cycle.md
      - Sweeps: sweeps.md
      - Speed: speed.md
      - Reading the report: report.md
      - OpenSim round trip: opensim.md
      - The live designer: designer.md
      - Support strategies: strategies.md
  - API reference:
      - Overview: api/index.md
      - sitstand (the Python API): api/sitstand.md
      - sitstand.scenarios: api/scenarios.md
      - sitstand.optimize: api/optimize.md
      - sitstand.dynamics: api/dynamics.md
      - sitstand.mechanism: api/mechanism.md
      - sitstand.body: api/body.md
      - sitstand.trajectory: api/trajectory.md
      - sitstand.report: api/report.md
      - sitstand.io: api/io.md
      - sitstand.batch: api/batch.md
markdown_extensions:
  - toc:
      permalink: true
  - tables
  - admonition
plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: google
            show_submodules: true
            show_source: false
            show_root_heading: true
            heading_level: 1
            members_order: source
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: true
