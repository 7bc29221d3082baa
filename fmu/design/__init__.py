"""The controller's design: Theorem 1 LMI synthesis of K, its solver-independent verification, the
legs' effective inertia and geometric stiffness it accounts for, and the committed result (``gains.json``).

``python -m fmu.synthesize`` (:mod:`fmu.design.cli`) runs it; the design studies behind the
defaults are in fmu/DESIGN_NOTES.md.
"""
