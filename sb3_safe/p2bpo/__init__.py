from sb3_safe.p2bpo.p2bpo import P2BPO
from sb3_safe.p2bpo.policies import CnnPolicy, MlpPolicy, MultiInputPolicy

__all__ = ["P2BPO", "CnnPolicy", "MlpPolicy", "MultiInputPolicy"]
