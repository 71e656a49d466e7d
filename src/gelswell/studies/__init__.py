"""Studies built on the solvers: the paper's figures and table, parameter sweeps and fits
of measured curves."""
