# This file is here just to define MlpPolicy/CnnPolicy/MultiInputPolicy
# that work for SACLag
from sb3_safe.common.off_policy_policies import CostSACCnnPolicy, CostSACMultiInputPolicy, CostSACPolicy

MlpPolicy = CostSACPolicy
CnnPolicy = CostSACCnnPolicy
MultiInputPolicy = CostSACMultiInputPolicy
