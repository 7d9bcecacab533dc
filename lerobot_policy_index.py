"""LeRobot plugin discovery shim: LeRobot imports the module named like the distribution."""

import lerobot_index  # noqa: F401
