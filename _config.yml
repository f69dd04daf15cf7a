title: "flexexo: an open reproduction of ISTSMC for a flexible upper-limb exoskeleton"
author: flexexo developers
copyright: "2026"
only_build_toc_files: true
exclude_patterns: ["book/_ext/**", ".venv", ".venv/**", ".stage", ".stage/**", ".pytest_cache", ".pytest_cache/**", "_build", "_build/**", "tests/**", "benchmarks/**", "scripts/**", "flexexo/**", "reproduction/**", "out/**", "README.md", "**.ipynb_checkpoints"]

execute:
  execute_notebooks: force
  timeout: 900
  allow_errors: false
  stderr_output: show

parse:
  myst_enable_extensions:
    - amsmath
    - dollarmath
    - colon_fence
    - deflist

bibtex_bibfiles:
  - book/references.bib

html:
  use_repository_button: false
  use_issues_button: false
  use_edit_page_button: false

sphinx:
  local_extensions:
    page_scripts: book/_ext
    verdict_cells: book/_ext
    table_cells: book/_ext
    equation_numbers: book/_ext
  extra_extensions:
    - sphinx-mathjax-offline
    - sphinx.ext.autodoc
    - sphinx.ext.napoleon
  config:
    bibtex_reference_style: author_year
    nb_execution_raise_on_error: true
    nb_render_markdown_format: myst
    # the static book shows the interactive chapter's default figure, never its widgets:
    # no widget JavaScript from the network
    nb_ipywidgets_js: {}
    numfig: true
    math_numfig: true
    # the book's own equations read (B1), (B2), …: the paper's keep their printed numbers
    math_eqref_format: "(B{number})"
    # ... and so do its numbered figures and tables, Figure B1, Table B1: "Figure 4" and
    # "Table 2" are always the paper's
    numfig_format: {"figure": "Figure B%s", "table": "Table B%s"}
    suppress_warnings: ["mystnb.unknown_mime_type"]
    napoleon_numpy_docstring: true
    napoleon_google_docstring: false
    napoleon_use_rtype: false
    napoleon_use_ivar: true
    autodoc_member_order: bysource
    autodoc_default_options: {"show-inheritance": false, "no-value": true}
    # numpydoc types ("(2,) array_like", "float or None") are prose, not Python names
    nitpick_ignore_regex: [["py:class", ".*"], ["py:obj", "(optional|default|array_like|callable)"]]
