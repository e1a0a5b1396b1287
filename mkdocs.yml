# The repac documentation site: `nox -s docs` builds it (offline, --strict), and
# `mkdocs serve -a 127.0.0.1:8000` serves it while you write. tests/test_docs.py builds it
# in the test suite and runs every code example on it.
site_name: repac
site_description: A framework for skills-based industrial robot applications
docs_dir: docs
strict: true
exclude_docs: |
  _hooks/
  figures/*.py

theme:
  name: material
  font: false            # no web fonts: the site is built and read offline
  features:
    - content.code.copy
    - navigation.sections
    - navigation.indexes
    - toc.follow
  palette:
    - scheme: default
      primary: indigo

hooks:
  - docs/_hooks/generate.py   # the reference pages, generated from the code at build time

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          inventories: []       # no inventories fetched from the network
          options:
            show_source: false
            show_root_heading: true
            members_order: source
            docstring_style: sphinx
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: true

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.details

validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    absolute_links: warn
    unrecognized_links: warn
    anchors: warn

nav:
  - Home: index.md
  - Install: install.md
  - Tutorials:
      - tutorials/index.md
      - Your first primitive skill: tutorials/first-primitive-skill.md
      - A composite skill on the cell: tutorials/composite-skill.md
      - Object-centred skills and the blackboard: tutorials/object-centred-skills.md
      - Testing skills: tutorials/testing-skills.md
      - A mission in your own domain: tutorials/mission-in-your-domain.md
      - Publishing and installing: tutorials/marketplace.md
      - Serving a cell over zenoh: tutorials/zenoh.md
  - Guide:
      - The demo on the simulated cell: guide/demo.md
      - Skills and the control structure: guide/skills.md
      - Action plans (stage 1): guide/plans.md
      - Configuration: guide/configuration.md
      - The blackboard (stage 2): guide/blackboard.md
      - Missions and the planner (stage 3): guide/missions.md
      - Several cells, one mission: guide/cells.md
      - The execution record and resume: guide/record-and-resume.md
      - Plugins: guide/plugins.md
      - The marketplace: guide/marketplace.md
      - Layout and packages: guide/layout.md
      - Benchmarks: guide/benchmarks.md
  - Reference:
      - reference/index.md
      - Command line: reference/cli.md
      - Configuration keys: reference/configuration.md
      - Hooks: reference/hooks.md
      - Public API: reference/api.md
      - Value types: reference/values.md
      - Planner backends: reference/planners.md
      - Control structure: reference/states.md
  - Plugins:
      - plugins/index.md
