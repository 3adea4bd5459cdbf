# Documentation site: `make docs` serves it, `make lint` builds it strictly.
site_name: lce_core
site_description: Electro-viscoelastic nematic liquid crystal elastomers in dolfinx
docs_dir: docs
site_dir: results/site
strict: true
# a link to a heading that does not exist fails the strict build too
validation:
  links:
    anchors: warn
theme:
  name: mkdocs
hooks:
  - docs/hooks.py
# the hook is code, not a page
exclude_docs: |
  hooks.py
  __pycache__/
nav:
  - Overview: index.md
  - Cases: cases.md
  - Parameters: parameters.md
  - Outputs: outputs.md
  - Workflow: workflow.md
  - Workflow config: config.md
  - Numerics: numerics.md
  - Stability: stability.md
  - Performance log: performance.md
  - Notes on the paper: paper-notes.md
  - Architecture: architecture.md
