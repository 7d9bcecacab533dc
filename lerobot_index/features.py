"""The layout of InDex's data, defined once: where the arm and the hand sit in the 12-D state and action,
and the feature key of the hand history (LeRobot's own keys come from `lerobot.utils.constants`)."""

EEF_DIMS = 6
"""action[:6]: EEF translation delta (m) and axis-angle rotation delta (rad); state[:6]: EEF pose."""
HAND_DIMS = 6
"""action[6:12]: hand joint targets (rad); state[6:12]: measured hand joints (rad)."""
EEF_SLICE = slice(0, EEF_DIMS)
HAND_SLICE = slice(EEF_DIMS, EEF_DIMS + HAND_DIMS)
"""The hand part of `observation.state` and `action`: `action[..., HAND_SLICE]`."""
HAND_HISTORY_STEPS = 3
HAND_HISTORY_KEY = "observation.hand_history"
"""The last `HAND_HISTORY_STEPS` measured hand joint vectors, oldest first (18-D): the paper's q_hist."""
