"""Offline tools: closed-loop simulation, Monte Carlo campaigns (local and Dask), design sweeps, plots."""
