"""The particle connection (paper Sec. III): particle snapshots read and written as the particle
codes write them, the continuum fields sampled where the particles are, particle initial
conditions from a case, and the comparison of a snapshot with a run."""
