site_name: jaxdeploy
site_description: Differentiable inverse design of soft deployable structures made of core-shell inflatables (JAX).
# Relative links to .html files, so that site/index.html can be opened straight from disk.
use_directory_urls: false
strict: true
# Broken links and anchors are warnings, hence errors under --strict.
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

theme:
  name: material
  # No web fonts: the pages use the system fonts and request nothing from outside (they open offline).
  font: false
  features:
    - navigation.sections
    - navigation.top
    - toc.follow
    - content.code.copy
  palette:
    - scheme: default
      primary: teal
      toggle:
        icon: material/weather-night
        name: Dark mode
    - scheme: slate
      primary: teal
      toggle:
        icon: material/weather-sunny
        name: Light mode

markdown_extensions:
  - admonition
  - attr_list
  - footnotes
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - pymdownx.superfences

hooks:
  - docs/hooks.py
exclude_docs: |
  hooks.py
  javascripts/vendor/mathjax/README.md

# The search worker's file:// polyfill, vendored (docs/javascripts/vendor/mathjax/README.md): the offline
# plugin adds a CDN copy only when no iframe-worker polyfill is named here.
extra:
  polyfills:
    - javascripts/vendor/iframe-worker/shim.js

# MathJax vendored from the npm registry (docs/javascripts/vendor/mathjax/README.md): no CDN request.
extra_javascript:
  - javascripts/mathjax.js
  - javascripts/vendor/mathjax/tex-svg-full.js

plugins:
  - search
  # offline: search works from file:// (site/index.html opened from disk, no server).
  - offline
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            # The docstrings are plain text with ``code`` spans (no Google/NumPy sections):
            # render them as Markdown, without section parsing.
            docstring_style: null
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_symbol_type_heading: true
            show_signature_annotations: false
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2
            show_bases: false
            show_if_no_docstring: false

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Architecture: architecture.md
  - Theory:
      - Materials and tubes: theory/materials-and-tubes.md
      - Bulging and shells: theory/bulging.md
      - Deployment sequence: theory/inflation.md
      - Deployed elements as rods: theory/rods.md
      - The deployment path: theory/path.md
      - Contact: theory/contact.md
      - Inverse design: theory/design.md
      - Tolerance analysis: theory/tolerance.md
      - Gridshells and 3D rods: theory/gridshells.md
      - Stretching of undeployed tubes: theory/stretching.md
  - Reliability: reliability.md
  - API reference:
      - Overview: api/index.md
      - Physics: api/physics.md
      - Inflation: api/inflation.md
      - Rods: api/rods.md
      - Sparse core, 3D contact, gridshells: api/rods3d.md
      - Continuum reference solver: api/continuum.md
      - Paper scenes: api/scenes.md
      - Design: api/design.md
      - Command line and JSON: api/apps.md
