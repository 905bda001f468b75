"""What the paper states, named once: its constants and its success tables (Figs. 5-8) of Sugita,
Tani & Butz (2011), each with the part of the paper it comes from (book/choices.md gives each one's source and the kit's reading of it).

Table rows: moveto, orient-30, -18, +0, +18, +30; columns: blue, cyan, green, yellow, orange,
magenta (the order of `interactions.ALL_INTERACTIONS`), in percent. The paper shows no RGB + linear
table for Blocks 3 and 4. Each table is the paper's figure for that (block, setup); the text does
not say whether it is one network or a mean over its three networks.
"""

import numpy as np

# The robot and its world (the paper's experimental set-up; book/choices.md, World)
ROBOT_DIAMETER_CM = 24.0  # the robot's round body
ROBOT_HEIGHT_CM = 14.0  # the robot's height; its camera sits at half of it (book/choices.md, Vision)
OBJECT_DIAMETER_CM = 13.0  # the cylinders
OBJECT_HEIGHT_CM = 25.0  # the cylinders' height
AREA_DEPTH_CM = 134.0  # the area the objects are placed in: depth ...
AREA_WIDTH_CM = 120.0  # ... and width (where it lies relative to the robot is a choice: snnpb.calibration)
# Datasets (the paper's training data; book/choices.md, Datasets)
TARGET_ONLY_SEQUENCES = 20  # teacher sequences per interaction with the target alone
SEQUENCES_PER_DUMMY_COLOUR = 20  # teacher sequences per interaction with a dummy, per each of the five other colours
# Learning (the paper's "Learning", Algorithm 1; book/choices.md, Learning)
LEARNING_ITERATIONS = 30_000  # iterations of Algorithm 1, in every experiment
# Recognition and the imitation test (the paper's "Testing Recognition and Imitation"; book/choices.md, Recognition and Imitation test)
RECOGNITION_EXAMPLES = 12  # fresh teacher examples per interaction that recognition fits u_i to
TEST_SCENES = 280  # fresh random scenes per interaction in the imitation test
TEST_STEPS = 250  # closed-loop steps per test episode
HOLD_STEPS = 100  # consecutive steps the interaction's condition must hold for a success
MOVETO_RADIUS_CM = 40.0  # moveto: the target's centre within this distance (and not touching it)
ORIENTTO_TOLERANCE_DEG = 6.0  # orientto: |theta - phi| within this

PAPER_TABLES = {
    ("1", "hue-linear"): [
        [0, 0, 0, 0, 0, 0],
        [9, 4, 24, 12, 13, 12],
        [6, 45, 20, 7, 11, 12],
        [33, 89, 33, 7, 7, 2],
        [21, 56, 53, 7, 10, 8],
        [16, 17, 33, 14, 10, 14],
    ],
    ("1", "rgb-linear"): [
        [0, 0, 0, 0, 0, 0],
        [15, 16, 26, 15, 9, 9],
        [9, 49, 23, 24, 13, 9],
        [22, 99, 21, 14, 6, 5],
        [30, 20, 31, 31, 10, 10],
        [16, 5, 29, 14, 6, 7],
    ],
    ("1", "hue-gaussian"): [
        [0, 0, 0, 0, 0, 0],
        [2, 0, 5, 9, 7, 6],
        [3, 23, 9, 14, 8, 3],
        [36, 91, 60, 9, 6, 3],
        [44, 21, 22, 3, 2, 5],
        [36, 2, 8, 8, 6, 9],
    ],
    ("2", "hue-linear"): [
        [38, 87, 35, 7, 3, 9],
        [5, 2, 2, 3, 4, 15],
        [14, 18, 4, 2, 2, 7],
        [35, 80, 14, 2, 0, 0],
        [5, 15, 13, 1, 1, 1],
        [21, 30, 7, 1, 1, 3],
    ],
    ("2", "rgb-linear"): [
        [42, 89, 33, 0, 0, 18],
        [39, 20, 5, 3, 4, 8],
        [41, 64, 18, 3, 1, 7],
        [39, 85, 16, 12, 0, 5],
        [4, 11, 21, 6, 4, 3],
        [9, 3, 14, 5, 12, 5],
    ],
    ("2", "hue-gaussian"): [
        [29, 90, 31, 4, 1, 0],
        [24, 25, 5, 0, 0, 1],
        [14, 11, 13, 1, 1, 1],
        [2, 3, 19, 3, 3, 1],
        [1, 0, 8, 3, 2, 1],
        [1, 0, 1, 1, 2, 1],
    ],
    ("3", "hue-linear"): [
        [95, 91, 84, 82, 81, 85],
        [68, 41, 58, 61, 57, 64],
        [82, 75, 63, 46, 76, 76],
        [96, 91, 84, 87, 87, 89],
        [64, 66, 58, 70, 65, 78],
        [49, 32, 60, 53, 48, 61],
    ],
    ("3", "hue-gaussian"): [
        [94, 53, 35, 18, 11, 25],
        [40, 15, 11, 22, 20, 17],
        [59, 40, 16, 33, 50, 27],
        [96, 88, 90, 92, 87, 90],
        [43, 30, 25, 39, 16, 20],
        [16, 15, 17, 22, 16, 17],
    ],
    ("4", "hue-linear"): [
        [98, 97, 98, 97, 90, 85],
        [78, 77, 76, 80, 80, 76],
        [76, 81, 86, 76, 86, 75],
        [74, 88, 92, 87, 88, 74],
        [89, 76, 88, 89, 74, 89],
        [73, 75, 83, 85, 75, 89],
    ],
    ("4", "hue-gaussian"): [
        [95, 96, 95, 93, 87, 88],
        [91, 83, 82, 85, 89, 91],
        [92, 93, 94, 84, 93, 89],
        [89, 96, 97, 96, 95, 93],
        [96, 94, 95, 95, 87, 95],
        [82, 93, 91, 93, 81, 93],
    ],
}


def paper_table(block_name, setup: str):
    """(6, 6) success fractions of the paper's figure, or None where the paper shows none."""
    table = PAPER_TABLES.get((str(block_name), setup))
    return None if table is None else np.array(table, dtype=float) / 100.0
