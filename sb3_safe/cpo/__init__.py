from sb3_safe.cpo.cpo import CPO
from sb3_safe.cpo.policies import CnnPolicy, MlpPolicy, MultiInputPolicy

__all__ = ["CPO", "CnnPolicy", "MlpPolicy", "MultiInputPolicy"]
