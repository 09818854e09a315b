from sb3_safe.sac_lag.policies import CnnPolicy, MlpPolicy, MultiInputPolicy
from sb3_safe.sac_lag.sac_lag import SACLag

__all__ = ["CnnPolicy", "MlpPolicy", "MultiInputPolicy", "SACLag"]
