# This file is here just to define MlpPolicy/CnnPolicy/MultiInputPolicy
# that work for TD3Lag (and DDPGLag)
from sb3_safe.common.off_policy_policies import CostTD3CnnPolicy, CostTD3MultiInputPolicy, CostTD3Policy

MlpPolicy = CostTD3Policy
CnnPolicy = CostTD3CnnPolicy
MultiInputPolicy = CostTD3MultiInputPolicy
