import itertools

import numpy as np
import pytest

from proxexp.control.brakes import BRAKE_CONFIGS, N_BRAKE_CONFIGS, config_index, free_joints


def test_nine_configs_are_exactly_one_brake_off_per_finger():
    # Enumerate all 64 brake vectors independently and keep those with one release per finger.
    wanted = {
        b
        for b in itertools.product([False, True], repeat=6)
        if b[:3].count(False) == 1 and b[3:].count(False) == 1
    }
    got = {tuple(bool(x) for x in row) for row in BRAKE_CONFIGS}
    assert N_BRAKE_CONFIGS == 9
    assert len(got) == 9
    assert got == wanted


def test_index_order_and_inverse():
    for i in range(9):
        left, right = free_joints(i)
        assert not BRAKE_CONFIGS[i, left] and not BRAKE_CONFIGS[i, 3 + right]
        assert config_index(BRAKE_CONFIGS[i]) == i
    assert free_joints(0) == (0, 0) and free_joints(5) == (1, 2)


def test_configs_read_only_and_bad_vector_rejected():
    with pytest.raises(ValueError):
        BRAKE_CONFIGS[0, 0] = False
    with pytest.raises(ValueError):
        config_index(np.ones(6, dtype=bool))
