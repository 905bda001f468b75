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

# >>> PLACEHOLDER: the one place the repository address is set. Replace EXAMPLE with the real
# >>> owner before publishing; the launch and repository buttons all read it from here.
repository:
  url: https://github.com/EXAMPLE/snnpb-course-kit
  path_to_book: ""
  branch: main

launch_buttons:
  notebook_interface: jupyterlab
  binderhub_url: https://mybinder.org
  colab_url: https://colab.research.google.com
  jupyterhub_url: ""  # fill in your course's JupyterHub address to get a JupyterHub button

html:
  use_repository_button: true
  use_issues_button: false
  use_edit_page_button: false
  home_page_in_navbar: true

sphinx:
  # merge the options below into the ones Jupyter Book derives from this file
  # (without it, html_theme_options here would replace the launch and repository settings)
  recursive_update: true
  config:
    bibtex_reference_style: author_year
    html_theme_options:
      # sphinx-book-theme header buttons: download the page (.ipynb / .md / .pdf), full screen
      use_download_button: true
      use_fullscreen_button: true
