# Table of contents of the book (Jupyter Book 1, sphinx-external-toc).
# Reference: https://jupyterbook.org/en/stable/structure/toc.html
format: jb-book
root: book/intro
chapters:
  - file: book/01_world_and_teacher
  - file: book/02_the_snnpb
  # Later chapters, in reading order, as they are written:
  # - file: book/02_vision
  # - file: book/03_...
  # ...
  # - file: book/12_...
