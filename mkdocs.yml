site_name: ioda
site_description: Partitioned control of learned robot policies with Imaginary Out-of-Distribution Actions
repo_name: ioda
docs_dir: docs
exclude_docs: |
  scripts/
strict: true
extra_css:
  - stylesheets/extra.css   # no table or code block wider than the page (make check-site)

theme:
  name: material
  font: false   # no web fonts: the site reads offline and asks no third party
  features:
    - content.code.copy
    - navigation.sections
    - navigation.top
    - toc.follow
  palette:
    - scheme: default
      toggle:
        icon: material/brightness-7
        name: Dark mode
    - scheme: slate
      toggle:
        icon: material/brightness-4
        name: Light mode

nav:
  - Overview: index.md
  - Install: install.md
  - Quickstart: quickstart.md
  - Concepts: concepts.md
  - "Choosing a detector, metric and search": choosing.md
  - Runtime monitors: monitors.md
  - Write a plugin: plugins.md
  - Add a task: tasks.md
  - Sweeps: sweeps.md
  - Benchmarks: benchmarks.md
  - Leaderboard: leaderboard.md
  - "Task: lander": lander.md
  - "Leaderboard: lander": leaderboard_lander.md
  - "Leaderboard: pour": leaderboard_pour.md
  - "Leaderboard: pour, monitors": leaderboard_pour_monitors.md
  - "Leaderboard: across tasks": leaderboard_tasks.md
  - Run a user study: study.md
  - A growing D: growing.md
  - Vector envs: vector.md
  - Performance: performance.md
  - Safety and reliability: safety.md
  - FAQ and troubleshooting: faq.md
  - API overview: api.md
  - API reference:
      - ioda: reference/index.md
      - ioda.core: reference/core.md
      - Detectors: reference/detectors.md
      - Metrics: reference/metrics.md
      - Searches: reference/searches.md
      - Test kits: reference/testing.md
      - Benchmarks and reports: reference/bench.md
      - Tasks: reference/tasks.md
      - Live play and studies: reference/play.md

markdown_extensions:
  - admonition
  - attr_list
  - def_list
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - pymdownx.superfences
  - pymdownx.snippets:
      # Code files of the example package are included verbatim, so the tutorial
      # cannot drift from the code that check_example.sh installs and tests.
      base_path: ["."]
      check_paths: true

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: google
            docstring_options:
              # State arguments are array-likes left unannotated on purpose (a (d,)
              # state or an (n, d) batch, lists included); their docs say the shape.
              warn_missing_types: false
            docstring_section_style: list
            merge_init_into_class: true
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: true
            separate_signature: true
            signature_crossrefs: true
            members_order: source
            show_if_no_docstring: false
            heading_level: 2
