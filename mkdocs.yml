# Documentation site: `mkdocs build --strict` (run by .ci/run and tests/test_docs.py).
# Navigation and API pages are generated (docs/_site_tools/gen_pages.py): a new docs/*.md
# page or a new module under src/dfiglab appears without editing this file.
site_name: dfiglab
site_description: Impedance-based stability analysis of a DFIG with RSC vector control and PLL on a weak grid
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  _site_tools/
theme:
  name: material
  font: false          # system fonts: the site makes no requests to font servers
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy
    - search.highlight
hooks:
  - docs/_site_tools/hooks.py
plugins:
  - search
  - gen-files:
      scripts:
        - docs/_site_tools/gen_pages.py
  - literate-nav:
      nav_file: SUMMARY.md
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            # numpydoc layout slips in a docstring (a sentence read as a parameter) are
            # docstring lint, not a broken site: they do not fail the strict build
            docstring_options:
              warnings: false
            show_source: false
            show_root_heading: false
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: false
            heading_level: 2
            show_submodules: false
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.superfences
  - pymdownx.highlight
