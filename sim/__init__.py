"""Stand-ins for the outside world: the synthetic aerial world and the simulated vehicle."""
