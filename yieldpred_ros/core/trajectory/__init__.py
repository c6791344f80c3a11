"""Trajectory stage: max-entropy IRL over a CasADi trajectory optimiser (paper section IV)."""
