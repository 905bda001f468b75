# Table of contents of the book (Jupyter Book 1, sphinx-external-toc).
# Reference: https://jupyterbook.org/en/stable/structure/toc.html
format: jb-book
root: book/intro
chapters:
  - file: book/01_world_and_teacher
  - file: book/02_the_snnpb
  - file: book/03_block1_one_interaction
  - file: book/04_block2_asymmetry
  - file: book/05_block3_recombination
  - file: book/06_block4_compositionality
  - file: book/07_encodings
  - file: book/08_behaviour_maps
  - file: book/09_concept_space
  - file: book/10_second_order_weights
  - file: book/11_braitenberg_codes
