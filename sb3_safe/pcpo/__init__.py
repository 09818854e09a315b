from sb3_safe.pcpo.pcpo import PCPO
from sb3_safe.pcpo.policies import CnnPolicy, MlpPolicy, MultiInputPolicy

__all__ = ["PCPO", "CnnPolicy", "MlpPolicy", "MultiInputPolicy"]
