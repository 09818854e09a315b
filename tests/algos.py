"""The five safe algorithms and tiny settings that make them run in a fraction of a second."""

from sb3_safe import CPPOPID, IPO, P2BPO, P3O, PPOLag

ALGOS = [PPOLag, CPPOPID, IPO, P3O, P2BPO]
ALGO_IDS = [cls.__name__ for cls in ALGOS]

#: the shared knobs for fast test runs (the algorithms' own defaults are OmniSafe-sized)
TINY = dict(n_steps=64, batch_size=32, n_epochs=2, policy_kwargs=dict(net_arch=[16]))
