from sb3_safe.unconstrained_ppo.policies import CnnPolicy, MlpPolicy, MultiInputPolicy
from sb3_safe.unconstrained_ppo.unconstrained_ppo import UnconstrainedPPO

__all__ = ["CnnPolicy", "MlpPolicy", "MultiInputPolicy", "UnconstrainedPPO"]
