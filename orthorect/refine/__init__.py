"""Refinement of scene models from ground control points (seed 000's LOS correction, seed 001's
QDE exterior orientation), accuracy reports and the papers' experiments."""
