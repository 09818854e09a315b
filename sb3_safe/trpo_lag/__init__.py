from sb3_safe.trpo_lag.trpo_lag import TRPOLag
from sb3_safe.trpo_lag.policies import CnnPolicy, MlpPolicy, MultiInputPolicy

__all__ = ["CnnPolicy", "MlpPolicy", "MultiInputPolicy", "TRPOLag"]
