site_name: occluded-grasp
site_description: Learning to grasp the ungraspable, reproducible with pip install
repo_name: occluded-grasp
docs_dir: docs
strict: true
validation:
  anchors: warn
  unrecognized_links: warn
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
  - Scaling out: scaling.md
  - Policy selection: selector.md
  - Results: results.md
  - Tutorials:
      - tutorials/index.md
      - Gymnasium and Stable-Baselines3: tutorials/gymnasium-and-sb3.md
      - Train and evaluate your own policy: tutorials/train-and-evaluate.md
      - Your own selector: tutorials/own-selector.md
      - An ADR config: tutorials/adr-config.md
  - API reference:
      - occluded_grasp_env: api/occluded-grasp-env.md
      - occluded_grasp_agents: api/occluded-grasp-agents.md
      - policy_selector: api/policy-selector.md
  - Design: design.md
  - Differences from the original: differences.md
  - Experiments:
      - experiments/index.md
      - Experiment journal: experiments/journal.md
      - Reliability levers: experiments/levers.md
      - Speed of the training loop: experiments/speed.md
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
