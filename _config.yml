# Jupyter Book 1 configuration for the sNNPB course kit.
# Build from the repository root:   jupyter-book build .
# CI builds with                    jupyter-book build -W -n --keep-going .
# Reference: https://jupyterbook.org/en/stable/customize/config.html

title: The sNNPB course kit
author: The sNNPB course kit authors
copyright: "2025"
only_build_toc_files: true

# Only book/ is built: everything else in the repository is code, tests or build output.
exclude_patterns:
  - _build
  - .ci
  - .ci-venv
  - venv
  - .venv
  - "**/.ipynb_checkpoints"
  - .pytest_cache
  - .hypothesis
  - README.md
  - tests
  - benchmarks
  - snnpb
  - data
  - runs
  - book/_static
  # the chapters' jupytext text files (jupytext.toml): the book reads the paired .ipynb, and a
  # 03_x.md beside 03_x.ipynb would be a second file for the same document
  - book/text

# The notebooks carry their stored outputs; the build never runs them.
# (The tests run them: pytest --nbval.)
execute:
  execute_notebooks: "off"

parse:
  myst_enable_extensions:
    - amsmath
    - dollarmath
    - colon_fence
    - deflist
    - substitution

bibtex_bibfiles:
  - book/references.bib

# The kit's public repository: the one place its address is set. Empty: no public copy yet, so the
# book shows no launch (Binder, Colab) or repository button and every chapter's first cell tells
# the reader how to install the kit from their own copy. To publish, run
#     python -m snnpb.book.publish https://github.com/OWNER/REPO
# which sets the address here and writes it into the chapters' first cells (Colab opens the stored
# notebooks); the buttons then appear when the book is built (book/_ext/offline_book.py).
repository:
  url: ""
  path_to_book: ""
  branch: main

launch_buttons:
  notebook_interface: jupyterlab
  binderhub_url: https://mybinder.org
  colab_url: https://colab.research.google.com
  jupyterhub_url: ""  # fill in your course's JupyterHub address to get a JupyterHub button

html:
  # use_repository_button: on exactly when repository.url is set (book/_ext/offline_book.py)
  use_issues_button: false
  use_edit_page_button: false
  home_page_in_navbar: true

sphinx:
  # book/_ext/offline_book.py: each script once per page, no CDN link from matplotlib's players
  local_extensions:
    offline_book: book/_ext
  # merge the options below into the ones Jupyter Book derives from this file
  # (without it, html_theme_options here would replace the launch and repository settings)
  recursive_update: true
  config:
    bibtex_reference_style: author_year
    # MyST-NB: a cell's stdout (and its stderr) in one output box, however the kernel split it
    nb_merge_streams: true
    # Offline book (no CDN): the JavaScript comes from book/_static/vendor/, pinned and checked by
    # `python -m snnpb.book.assets check` (see snnpb/book/assets.py; versions are part of the paths below).
    # Keep the folder at book/_static: a `_static` at the repository root would make Jupyter Book
    # add every .js file in it to every page.
    html_static_path:
      - book/_static
    # book/_static/book.css: folded cells wrap their long lines
    html_css_files:
      - book.css
    # book/_static/figures-full-size.js: a tap on an animation's frame opens it full size
    html_js_files:
      - figures-full-size.js
    # MathJax 3; relative to _static/. Its fonts and TeX extensions are fetched next to this file.
    mathjax_path: vendor/mathjax-3.2.2/es5/tex-mml-chtml.js
    # MyST-NB loads these on pages whose notebook has saved widget state (replaces its CDN default).
    nb_ipywidgets_js:
      vendor/requirejs-2.3.8/require.js: {}
      offline-widgets.js: {}  # book/_static/offline-widgets.js: where the manager finds its fonts
      vendor/html-manager-1.0.15/dist/embed-amd.js: {}
    html_theme_options:
      # sphinx-book-theme header buttons: download the page (.ipynb / .md / .pdf), full screen
      use_download_button: true
      use_fullscreen_button: true
