from sb3_safe.ipo.ipo import IPO
from sb3_safe.ipo.policies import CnnPolicy, MlpPolicy, MultiInputPolicy

__all__ = ["IPO", "CnnPolicy", "MlpPolicy", "MultiInputPolicy"]
