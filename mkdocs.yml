# The reference site: docs/ as its pages, and an API reference generated from the docstrings of
# ncs.__all__ (docs/reference.md). `mkdocs build --strict` turns every warning (a broken link, a
# docstring mkdocstrings cannot read) into an error; tests/test_site.py runs it.
site_name: ncs
site_description: Networked-control emulator for event-triggered stabilization over a delayed, rate-limited channel
docs_dir: docs
site_dir: site  # in .gitignore
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - Using ncs:
      - From Python: python.md
      - Python API: reference.md
      - Running a scenario: running.md
      - Scenario keys: scenario-keys.md
      - FMU plants: fmu.md
      - Recording and analysis: recording.md
      - "Foxglove: layouts and schemas": foxglove.md
      - What a scenario may make ncs do: trust.md
      - Plug-ins: plugins.md
      - Your own scheme: schemes.md
  - The paper in ncs:
      - Where the paper is loose: paper.md
      - The paper's figures: figures.md
      - The strongest adversary: adversary.md
      - What timing is worth: compare.md
      - The no-timing schemes: no-timing.md
  - Networks:
      - The channel: channel.md
      - Shared networks: network.md
      - Running over Zenoh: distributed.md
  - Inside ncs:
      - Architecture: architecture.md
      - Time and reproducibility: time.md
      - Performance: performance.md
      - Tests and CI: testing.md
markdown_extensions:
  - admonition
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
validation:
  # a link to a page or an anchor that does not exist is a warning, which --strict makes an error
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_root_heading: true
            show_source: false
            members_order: source
            filters: ["!^_"]
            show_signature_annotations: true
            separate_signature: true
