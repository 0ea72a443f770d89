"""Control laws for drawing: force filtering and admittance along the surface normal."""
