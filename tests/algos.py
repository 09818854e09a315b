"""The safe algorithms and tiny settings that make them run in a fraction of a second."""

from sb3_safe import CPO, CPPOPID, FOCOPS, IPO, P2BPO, P3O, PCPO, PPOLag, TRPOLag

ALGOS = [PPOLag, CPPOPID, IPO, P3O, P2BPO, FOCOPS]
ALGO_IDS = [cls.__name__ for cls in ALGOS]

#: the shared knobs for fast test runs (the algorithms' own defaults are OmniSafe-sized)
TINY = dict(n_steps=64, batch_size=32, n_epochs=2, policy_kwargs=dict(net_arch=[16]))

#: the trust-region methods: one natural-gradient step per update, no epochs or clip range, so the generic tests'
#: PPO-style settings (n_epochs, TINY) do not apply; tests/test_cpo.py runs the same checks on them
TRUST_REGION_ALGOS = [CPO, PCPO, TRPOLag]
TRUST_REGION_IDS = [cls.__name__ for cls in TRUST_REGION_ALGOS]
TINY_TRUST_REGION = dict(n_steps=64, batch_size=32, n_critic_updates=2, policy_kwargs=dict(net_arch=[16]))
