"""Discrete actions of the Habitat ObjectNav task (ids as in habitat-lab)."""

from __future__ import annotations

from enum import IntEnum


class Action(IntEnum):
    """ObjectNav action ids: forward 0.25 m, turns and looks 30 deg (task defaults)."""

    STOP = 0
    MOVE_FORWARD = 1
    TURN_LEFT = 2  # yaw decreases
    TURN_RIGHT = 3  # yaw increases
    LOOK_UP = 4
    LOOK_DOWN = 5
