"""Joint-space motion: limits, time-parameterisation (ruckig, toppra) and path checks."""
