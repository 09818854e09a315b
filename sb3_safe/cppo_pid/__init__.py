from sb3_safe.cppo_pid.cppo_pid import CPPOPID
from sb3_safe.cppo_pid.policies import CnnPolicy, MlpPolicy, MultiInputPolicy

__all__ = ["CPPOPID", "CnnPolicy", "MlpPolicy", "MultiInputPolicy"]
