from sb3_safe.ddpg_lag.ddpg_lag import DDPGLag
from sb3_safe.ddpg_lag.policies import CnnPolicy, MlpPolicy, MultiInputPolicy

__all__ = ["CnnPolicy", "DDPGLag", "MlpPolicy", "MultiInputPolicy"]
