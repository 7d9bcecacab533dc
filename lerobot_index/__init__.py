"""InDex for LeRobot: intent-conditioned arm-hand coordination for dexterous manipulation.

Imported by LeRobot's plugin discovery (through the `lerobot_policy_index` shim) in every `lerobot-*`
command, so it only registers: the γ processor step now; the policy config and env configs as they land.
Heavy modules (modeling, envs' simulator, converters) are imported where they are used.
"""

from lerobot_index.intent.processor import IntentProcessorStep

__version__ = "0.1.0"
__all__ = ["IntentProcessorStep", "__version__"]
