site_name: occluded-grasp
site_description: Learning to grasp the ungraspable, reproducible with pip install
repo_name: occluded-grasp
docs_dir: docs
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - Installation: installation.md
  - Environments: environments.md
  - Training: training.md
  - Policy selection: selector.md
  - Results: results.md
  - Design: design.md
  - Differences from the original: differences.md
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.arithmatex:
      generic: true
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths:
            - packages/occluded-grasp-env/src
            - packages/occluded-grasp-agents/src
            - packages/policy-selector/src
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            heading_level: 3
            members_order: source
            separate_signature: true
            show_signature_annotations: true
