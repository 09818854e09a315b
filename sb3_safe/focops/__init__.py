from sb3_safe.focops.focops import FOCOPS
from sb3_safe.focops.policies import CnnPolicy, MlpPolicy, MultiInputPolicy

__all__ = ["FOCOPS", "CnnPolicy", "MlpPolicy", "MultiInputPolicy"]
