"""The words of spin_thrusters.sh for what a thruster does to the vehicle (body FRD)."""

from __future__ import annotations

import numpy as np

from uwv_bringup.spin_thrusters import motion
from uwv_thrusters.allocation import configuration_matrix


def test_each_dof_and_sign_has_its_words_and_figure():
    cases = [([1, 0, 0, 0, 0, 0], 'pushes the vehicle forward (+X 2.00 N)'),
             ([-1, 0, 0, 0, 0, 0], 'pushes the vehicle aft (-X 2.00 N)'),
             ([0, 1, 0, 0, 0, 0], 'pushes the vehicle to starboard (+Y 2.00 N)'),
             ([0, 0, -1, 0, 0, 0], 'pushes the vehicle up (-Z 2.00 N)'),
             ([0, 0, 0, 1, 0, 0], 'rolls it starboard side down (+K 2.00 N m)'),
             ([0, 0, 0, 0, -1, 0], 'pitches it nose down (-M 2.00 N m)'),
             ([0, 0, 0, 0, 0, -1], 'turns it to port (-N 2.00 N m)'),
             ([0, 0, 0, 0, 0, 0.01], 'nothing (its column of the configuration matrix is zero)')]
    for column, words in cases:
        assert motion(np.array(column, dtype=float), 2.0) == words


def test_a_thruster_ahead_of_the_cg_pushing_down_pitches_the_nose_down():
    """r = (0.28, 0, 0), e = (0, 0, 1): r x e = (0, -0.28, 0), M < 0 in FRD (nose down)."""
    b = configuration_matrix(np.array([[0.28, 0.0, 0.0]]), np.array([[0.0, 0.0, 1.0]]))[:, 0]
    assert motion(b, 5.0) == 'pushes the vehicle down (+Z 5.00 N), pitches it nose down (-M 1.40 N m)'
