# This file is here just to define MlpPolicy/CnnPolicy/MultiInputPolicy
# that work for FOCOPS
from sb3_safe.common.policies import CostActorCriticCnnPolicy, CostActorCriticPolicy, CostMultiInputActorCriticPolicy

MlpPolicy = CostActorCriticPolicy
CnnPolicy = CostActorCriticCnnPolicy
MultiInputPolicy = CostMultiInputActorCriticPolicy
