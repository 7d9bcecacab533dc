"""InDex for LeRobot: intent-conditioned arm-hand coordination for dexterous manipulation.

Imported by LeRobot's plugin discovery (through the `lerobot_policy_index` shim) in every `lerobot-*`
command, so it only registers: the policy config `index`, the γ processor step and the `robosuite_dex`
env type; it changes nothing in LeRobot itself.
Heavy modules (modeling, envs' simulator, converters) are imported where they are used.
"""

from lerobot_index.configuration_index import IndexConfig
from lerobot_index.envs.configs import RobosuiteDexEnvConfig
from lerobot_index.intent.processor import IntentProcessorStep

__version__ = "0.1.0"
__all__ = ["IndexConfig", "IntentProcessorStep", "RobosuiteDexEnvConfig", "__version__"]
