"""The sb3-safe task suite: plain gymnasium envs whose per-step cost is ``info["cost"]``."""
