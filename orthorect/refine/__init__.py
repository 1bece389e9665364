"""Refinement of geometric models from ground control points: seed 000's LOS correction and seed
001's QDE exterior orientation for scene models, Grodecki & Dial's bias compensation for RPCs
(:mod:`.methods`, one table of them), and the accuracy reports (:mod:`.report`, :mod:`.run`)."""
