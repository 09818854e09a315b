from sb3_safe.p3o.p3o import P3O
from sb3_safe.p3o.policies import CnnPolicy, MlpPolicy, MultiInputPolicy

__all__ = ["P3O", "CnnPolicy", "MlpPolicy", "MultiInputPolicy"]
