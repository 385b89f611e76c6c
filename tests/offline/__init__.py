"""uvsitl.offline: simulate, Monte Carlo, Dask campaigns and sweeps."""
