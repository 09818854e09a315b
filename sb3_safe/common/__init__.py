"""Machinery shared by the safe algorithms: cost policies, cost buffers, the base algorithm, penalty state."""
