site_name: microbot-arena
site_description: A multi-robot testbed and its physics-simulated digital twin.
docs_dir: docs
strict: true
exclude_docs: |
  examples/
  griffe_rest.py
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    scheme: default
nav:
  - Home: index.md
  - Installing: installing.md
  - Architecture: architecture.md
  - Configuration: configuration.md
  - The arena command: commands.md
  - Extending: extending.md
  - Bringing your own code: lab.md
  - The console: console.md
  - Hardware: hardware.md
  - The robot's firmware: firmware.md
  - Environments: environments.md
  - Training at fleet scale: fleet.md
  - Experiments: experiments.md
  - Benchmarks: benchmarks.md
  - The stack:
      - The twin: twin.md
      - Perception: perception.md
      - Planning: planning.md
      - Control, safety and the mission: control-and-safety.md
  - Reference:
      - Config reference: reference/config.md
      - Radio protocol: protocol.md
      - API:
          - api/index.md
          - api/runtime.md
          - api/runs.md
          - api/perception.md
          - api/planning.md
          - api/control.md
          - api/safety.md
          - api/config.md
          - api/plugins.md
          - api/twin.md
          - api/hardware.md
          - api/envs.md
  - Changelog: changelog.md
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      check_paths: true
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            extensions:
              - docs/griffe_rest.py:RestRoles
            show_source: false
            show_root_heading: true
            members_order: source
            docstring_style: google
            show_if_no_docstring: false
            heading_level: 2
