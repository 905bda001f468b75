"""The constants the paper leaves open and the kit calibrates (book/choices.md, Teacher and episodes), in one place.

The paper fixes the teacher's equations (1)-(6) and reports that its episodes last about 70
steps (moveto) and about 20 steps (orientto). It does not give the robot's wheel separation,
where the 120 cm x 134 cm placement area lies relative to the robot, how close objects may be,
or when an episode ends. These values were chosen so that the teacher's mean episode lengths
fall in the accepted ranges (moveto 55-85, orientto 15-28; book/choices.md, Teacher and episodes) and the teacher, run
closed-loop as a policy, passes the imitation criterion in at least 99% of scenes for every
interaction. `book/01_world_and_teacher.ipynb` shows the calibration next to the paper's numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

from .paper import AREA_DEPTH_CM, AREA_WIDTH_CM


@dataclass(frozen=True)
class Calibration:
    """Calibrated constants of robot, scene placement and episode end. Lengths in cm."""

    wheel_separation: float = 8.0  # b in omega = (vR - vL) / b [cm]; sets how fast the robot turns
    area_near: float = -67.0  # x of the area's near edge: the robot stands at its centre, facing +x
    area_depth: float = AREA_DEPTH_CM  # placement area depth along x (paper: 134 cm)
    area_width: float = AREA_WIDTH_CM  # placement area width along y, centred on the robot (paper: 120 cm)
    min_object_distance: float = 50.0  # objects' centres at least this far from the robot's centre
    min_object_gap: float = 10.0  # free space between the two cylinders' surfaces
    corridor: float = 40.0  # dummy centre at least this far from the robot-target segment (book/choices.md, World)
    rest_threshold: float = (
        0.02  # episode ends when |vL| and |vR| < this [cm/step] (book/choices.md, Teacher and episodes)
    )
    max_episode_steps: int = 400  # cap on a teacher episode's length, in case it never settles


DEFAULT_CALIBRATION = Calibration()
