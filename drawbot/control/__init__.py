"""Control for drawing: the stroke's phase machine (:mod:`~drawbot.control.drawing`), force
filtering, admittance along the surface normal, error detection and touch localisation."""
