from sb3_safe.td3_lag.policies import CnnPolicy, MlpPolicy, MultiInputPolicy
from sb3_safe.td3_lag.td3_lag import TD3Lag

__all__ = ["CnnPolicy", "MlpPolicy", "MultiInputPolicy", "TD3Lag"]
