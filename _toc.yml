# Table of contents of the book (Jupyter Book 1, sphinx-external-toc), in reading order.
# Reference: https://jupyterbook.org/en/stable/structure/toc.html
# List only files that exist: a missing file is a build warning, and CI builds with -W.
format: jb-book
root: book/intro
parts:
  - caption: The world and the network
    chapters:
      - file: book/01_world_and_teacher
      - file: book/02_the_snnpb
  - caption: Reproduction
    chapters:
      - file: book/03_block1_one_interaction
      - file: book/04_block2_asymmetry
      - file: book/05_block3_recombination
      - file: book/06_block4_compositionality
      - file: book/07_encodings
  - caption: Dissection
    chapters:
      - file: book/08_behaviour_maps
      - file: book/09_concept_space
      - file: book/10_second_order_weights
      - file: book/11_braitenberg_codes
  - caption: Exploring
    chapters:
      - file: book/12_pb_explorer
      - file: book/13_why_second_order
        sections:
          - file: book/13_1_block3_new_colours
          - file: book/13_2_block4_offsets
          - file: book/13_3_network_or_recognition
          - file: book/13_4_more_seeds
      - file: book/14_concept_arithmetic
      - file: book/15_what_it_takes
        sections:
          - file: book/15_1_block1_offsets
          - file: book/15_2_block2_colours
          - file: book/15_3_block3_recombination
          - file: book/15_4_hard_block4
          - file: book/15_5_block4_leads
          - file: book/15_6_recognition_budget
          - file: book/15_7_what_makes_transfer_local
          - file: book/15_9_grid
  - caption: For the course
    chapters:
      - file: book/teachers
      - file: book/exercises
      - file: book/choices
      - file: book/glossary
      - file: book/references
