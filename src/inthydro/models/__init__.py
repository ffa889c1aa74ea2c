"""Right-hand sides and exact solutions of the hydrodynamic models."""
