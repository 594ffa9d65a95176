"""Reward vectors and decision, FMM local policy, look-around and the agents (paper 3.3, 3.4, appendix A.3)."""

