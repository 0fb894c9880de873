//! Monte Carlo noise sweeps.
