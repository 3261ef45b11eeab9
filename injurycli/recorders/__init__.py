"""Recorders: write the motion logs that injurycli scores, from inside a physics engine."""
